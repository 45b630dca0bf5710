"""The specification layer: every criterion as data (the sheets, harness/specs/sheets/*.toml), loaded once
(``load_sheets``), graded by one function (``grade_case``) that assess, tune, clear and run all call, each verdict
with its design margin (``judge``, ``design_margin``). docs/specs.md is the guide."""

from harness.specs.sheet import SHEET_NAMES, Constant, Sheet, Spec, builtin_sheets, load_sheets

__all__ = ["SHEET_NAMES", "Constant", "Sheet", "Spec", "builtin_sheets", "load_sheets", "Case", "SpecVerdict",
           "grade_case", "grade_values", "design_margin"]


def __getattr__(name: str):  # the grading, imported when first asked for (it imports the metrics, which import this)
    if name in ("Case", "grade_case", "grade_values"):
        from harness.specs import grade

        return getattr(grade, name)
    if name in ("SpecVerdict", "design_margin"):
        from harness.specs import judge

        return getattr(judge, name)
    raise AttributeError(name)
