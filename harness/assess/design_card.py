"""The scorecard's lead: each law's design margin at each point on the handling sheet (CONDUIT's design margin).

A cell of a law at a point holds its level (the worst level of the levelled specs graded there), its design margin
(the worst graded hard or soft spec's, + inside Level 1 or the limit, - outside; harness.specs.judge) and the spec
that limits it; every spec's verdict one click below. The law's stability margins (margins.csv, of the law at its
defaults) count for the series at its defaults. A cell's grade: ``pass`` with a design margin >= 0, ``mixed`` with
one in [-1, 0) (no further outside than a Level 2 boundary, no hard spec failed), ``fail`` otherwise; the
specs not graded (the run left the model's validity inside their window, an equivalent system that grades
nothing) are named with why, and never decide the grade.
"""

from __future__ import annotations

import html

import pandas as pd

from harness.assess.report_page import law_grid_html, markdown_table
from harness.flight_points import THESIS_POINTS

MIXED_FLOOR = -1.0  # the Level 2 / Level 3 boundary on the design-margin scale (harness.specs.judge)
LEVEL_ORDER = {"L1": 1, "L2": 2, "L3": 3, "L>3": 4}


def cell_verdicts(verdicts: pd.DataFrame, cell: dict, sheet: str = "handling") -> pd.DataFrame:
    """The verdicts behind one scorecard cell: the case's own on ``sheet`` and, for a law at its defaults, its
    stability margins at the point."""
    rows = verdicts[(verdicts["sheet"] == sheet) & (verdicts["point"] == cell["point"])]
    own = rows[(rows["campaign"] == cell["campaign"]) & (rows["series"] == cell["label"])]
    margins = rows[(rows["series"] == "stability margins") & (rows["controller"] == cell["series"])]
    return pd.concat([own, margins], ignore_index=True)


def design_columns(rows: pd.DataFrame) -> dict:
    """A cell's level, design margin, limiting spec, grade and the specs not graded (module docstring)."""
    graded = rows[(rows["verdict"] != "not-graded") & (rows["class"] != "check-only") & rows["margin"].notna()]
    levels = [LEVEL_ORDER[v] for v in graded["verdict"] if v in LEVEL_ORDER]
    not_graded = rows[rows["verdict"] == "not-graded"]
    if graded.empty:
        margin, spec = None, ""
    else:
        worst = graded.loc[graded["margin"].astype(float).idxmin()]
        margin, spec = float(worst["margin"]), worst["spec"]
    hard_failed = ((graded["class"] == "hard") & (graded["margin"].astype(float) < 0)).any()
    grade = ("fail" if margin is None or hard_failed or margin < MIXED_FLOOR else "pass" if margin >= 0 else "mixed")
    moving = rows[rows["robust"] == "no"] if "moved_by" in rows else rows.iloc[:0].assign(moved_by="")
    if not (rows["class"] == "hard").any():  # assess --campaign or --no-margins: no margin searched
        not_graded = pd.concat([not_graded, pd.DataFrame({"spec": ["stability margins"], "reason": [
            "not searched in this assessment (--campaign, --no-margins)"]})], ignore_index=True)
    return {"level": max(levels) if levels else None, "design_margin": margin, "limiting_spec": spec,
            "handling_grade": grade, "not_graded": " | ".join(f"{s}: {r}" for s, r in zip(not_graded["spec"],
                                                                                      not_graded["reason"])),
            "not_graded_specs": ", ".join(not_graded["spec"]),
            "not_robust": "; ".join(f"{s} ({m})" for s, m in zip(moving["spec"], moving["moved_by"]))}


def _level_text(level) -> str:
    return "no level" if level is None or pd.isna(level) else ("L>3" if level > 3 else f"L{int(level)}")


def cell_text(row) -> str:
    """'L1, margin +0.24 (sp_damping)'."""
    margin = row["design_margin"]
    if margin is None or pd.isna(margin):
        return "nothing graded"
    moves = " · moves" if isinstance(row.get("not_robust"), str) and row["not_robust"] else ""
    names = row.get("not_graded_specs")
    unsearched = " · margins not searched" if isinstance(names, str) and "stability margins" in names else ""
    return f"{_level_text(row['level'])}, margin {margin:+.2f} ({row['limiting_spec']}){moves}{unsearched}"


def design_lines(card: pd.DataFrame) -> dict[str, str]:
    """One sentence per law from its cells: where it holds Level 1 with a design margin >= 0, then each limiting
    spec where it falls short with its margin, then the specs not graded and where."""
    lines = {}
    for name, rows in card.groupby("series", sort=False):
        passing = list(rows.loc[rows["handling_grade"] == "pass", "point"])
        text = f"meets every graded spec at {_and(passing)}" if passing else "meets every graded spec at no point"
        short = rows[rows["handling_grade"] != "pass"]
        for spec, group in short.groupby("limiting_spec", sort=False):
            if not spec:
                text += f"; nothing graded at {_and(list(group['point']))}"
                continue
            low, high = group["design_margin"].min(), group["design_margin"].max()
            span = f"{low:+.2f}" if low == high else f"{low:+.2f} to {high:+.2f}"
            text += f"; limited by {spec} at {_and(list(group['point']))} (margin {span})"
        skipped = {}
        for _, row in rows.iterrows():
            names = row.get("not_graded_specs")
            for spec in (names.split(", ") if isinstance(names, str) and names else []):
                skipped.setdefault(spec, []).append(row["point"])
        for spec, points in skipped.items():
            text += f"; {spec} not graded at {_and(list(dict.fromkeys(points)))}"
        lines[name] = text + "."
    return lines


def _and(names: list[str]) -> str:
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def design_table(card: pd.DataFrame, points) -> pd.DataFrame:
    """The lead as text: one row per law, a cell per point (``cell_text``), and its sentence."""
    lines = design_lines(card)
    rows = []
    for name, group in card.groupby("series", sort=False):
        cells = {row["point"]: cell_text(row) for _, row in group.iterrows()}
        rows.append({"series": name, **{p: cells.get(p, "-") for p in points}, "where": lines[name]})
    return pd.DataFrame(rows)


def design_html(card: pd.DataFrame, verdicts: pd.DataFrame, points, css_class: str = "scorecard") -> str:
    """The lead as HTML: each cell coloured by its handling grade, its every spec's verdict folded under it."""
    def cell(row) -> tuple[str, str]:
        specs = cell_verdicts(verdicts, {**row, "label": row["label"]})
        moved = specs["moved_by"] if "moved_by" in specs else [""] * len(specs)
        items = "".join(f"<li>{html.escape(s)}: {html.escape(v)}"
                        f"{'' if pd.isna(m) else html.escape(f' ({m:+.2f})')}"
                        f"{'' if not r or pd.isna(r) else html.escape(f' - {r}')}"
                        f"{html.escape(f' [moves: {b}]') if isinstance(b, str) and b else ''}</li>"
                        for s, v, m, r, b in zip(specs["spec"], specs["verdict"], specs["margin"], specs["reason"],
                                                 moved))
        return row["handling_grade"], (f"<b>{html.escape(cell_text(row))}</b><details class='why'><summary>every spec"
                                       f"</summary><ul>{items}</ul></details>")

    return law_grid_html(card, points, "law", "where it holds and where it falls short", design_lines(card), cell,
                         css_class)


LEAD_TEXT = ("Each law at its defaults flown on the 1 deg/s q-step at Table 7.3's points, graded on the handling sheet "
             "(b747-harness specs --sheet handling): each cell its level (the worst level of the MIL-F-8785C Class III "
             "specs graded there: short-period damping, CAP, equivalent delay), its design margin (the worst graded "
             "hard or soft spec's: + inside Level 1 or the limit, 0 on the Level 1 boundary, -1 on the Level 2/3 one) "
             "and the spec that limits it, the law's stability margins at its defaults among them; 'every spec' "
             "unfolds each spec's verdict and margin. The step is graded over the 10 s after it, inside the "
             "derivative model's validity for every built-in law; a spec whose window a run leaves the model in, or "
             "whose equivalent system is not valid (first-order-like, the held and free zero disagreeing), is not "
             "graded, and says why. Green: design margin >= 0; amber: between -1 and 0 with no hard spec failed; "
             "red: otherwise. scorecard.csv holds the same (level, design_margin, limiting_spec, handling_grade, "
             "not_graded), verdicts.csv every spec's verdict of every case.")
SHEETS_TEXT = ("Every criterion the report grades by, as data (harness/specs/sheets/*.toml): what it is computed from, "
               "its window, its boundaries and its source ('ours' with its reason). Each constant that decides a "
               "verdict is a sheet's, with its plausible range; --specs FILE overrides any of them "
               "(docs/specs.md).")


def sheet_table(sheets: dict) -> pd.DataFrame:
    """One row per spec of every sheet: what the report grades by, from the sheets themselves."""
    rows = []
    for sheet in sheets.values():
        for spec in sheet.specs.values():
            rows.append({"sheet": sheet.name, "spec": spec.id, "class": spec.spec_class, "criterion": spec.criterion,
                         "manoeuvre": ", ".join(spec.manoeuvre), "window": spec.window,
                         "boundaries": _bounds_text(spec.boundaries), "source": spec.source + (
                             f" ({spec.reason})" if spec.reason else "")})
    return pd.DataFrame(rows)


def _bounds_text(bounds: dict) -> str:
    def one(value):
        if isinstance(value, dict):
            return ", ".join(f"{k} {one(v)}" for k, v in value.items())
        if isinstance(value, list):
            return f"[{', '.join(f'{v:g}' for v in value)}]"
        return f"{value:g}"

    return one(bounds)


def lead_markdown(card: pd.DataFrame) -> list[str]:
    from harness.assess.scorecard import is_variant

    if card.empty or "design_margin" not in card:
        return ["-"]
    main = card[~card["series"].map(is_variant)]
    return [markdown_table(design_table(main if len(main) else card, [p for p in THESIS_POINTS if p in set(card["point"])]))]


def lead_html(card: pd.DataFrame, verdicts) -> list[str]:
    """The lead table of the laws at their defaults, and their variants' folded below."""
    from harness.assess.scorecard import is_variant

    if card.empty or "design_margin" not in card:
        return ["<p>No series flies the q-step at the four points.</p>"]
    points = [p for p in THESIS_POINTS if p in set(card["point"])]
    variants = card["series"].map(is_variant)
    parts = [design_html(card[~variants] if (~variants).any() else card, verdicts, points)]
    if (~variants).any() and variants.any():
        parts.append(f"<details class='variants'><summary>The laws' variants (design points, gains): "
                     f"{card.loc[variants, 'series'].nunique()} series</summary>"
                     f"{design_html(card[variants], verdicts, points, 'scorecard variants')}</details>")
    return parts


