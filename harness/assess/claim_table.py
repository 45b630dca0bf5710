"""How a thesis claim is compared with ours: the table of claims and its tolerance rules.

Tolerances (``tolerance_rule``, one of the rules below): a value the thesis prints ("about 2 %", "0.356") matches
when ours rounds to it at the printed precision, within half a unit of its last printed digit (PRINTED_RULE);
a bound is the thesis's own; a word without a number ("almost no overshoot", "small steady-state error") is
read as the number given in the row with its reason; a yes/no claim is read from the numbers as its row says.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

COLUMNS = ["claim", "thesis_section", "thesis_value", "ours_value", "unit", "difference", "reason", "tolerance_rule",
           "matches", "window"]
PRINTED_RULE = "printed precision: within half a unit of the last digit printed (+-{tolerance:g})"
BOUND_RULE = "the thesis's bound"
# "small steady-state error" (7.6, 8.2.5) read as no more than the thesis's own 9.6.1 figures for the laws it
# calls so (PI NDI and PI SMC: about 2 % at cruise, 5 % at approach): what rounds to 5
SMALL_ERROR_PCT = 5.5
SMALL_ERROR_RULE = ("'small' read as |error| <= 5.5 %: the thesis's own 9.6.1 errors for these laws (about 2 % at "
                    "cruise, 5 % at approach), to its printed precision")
# "almost no overshoot / steady-state error" (9.5, 9.6.1, 9.6.2) read as under 1 % of the demand: the civil
# requirement's settling band, and less than a 1 deg/s figure's line width
ALMOST_NONE_PCT = 1.0
ALMOST_NONE_RULE = "'almost no' read as under 1 % of the demand: the civil settling band (7.5)"
YES_NO_RULE = "yes/no from the numbers"
NOT_MEASURABLE = "not measurable on JSBSim"  # a claim on a signal only the native plant has (the true disturbance)


def printed_tolerance(printed: str) -> float:
    """Half a unit of the last digit of a value as printed: '2' -> 0.5, '1.5' -> 0.05, '0.0633' -> 0.00005."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 0.5 * 10.0 ** -decimals


class ClaimTable:
    """The rows, and the one rule for comparing a value or a bound."""

    def __init__(self, graded: pd.DataFrame):
        self.rows: list[dict] = []
        self.campaigns = set(graded["campaign"])
        self.window = "the campaign's window: 10 s after the step, a pulse's 5 s plateau"  # each row's, unless given

    def has(self, *campaigns: str) -> bool:
        return all(c in self.campaigns for c in campaigns)

    def about(self, claim, section, thesis, ours, unit, tolerance=None, bound=None, reason="", why_missing="",
              rule=None, whole_run=None, window=None, native_only=False):
        """A claim with a value or a bound ('<' or '>'). A value printed by the thesis is given as its text
        (``thesis="1.5"``) and matched at its printed precision; ``tolerance`` (with ``rule`` saying why) is for
        a value the thesis does not print. ``why_missing`` says why a value (NaN) could not be had, when it is not
        the want of a steady state; ``whole_run``, ours over the whole run, for a claim read over the 10 s window;
        ``window``: what the claim is read over, when not the table's ``window``; ``native_only``: a claim on a signal
        only the native plant has, "not measurable" (neither kept nor differing) where it has no value."""
        missing = isinstance(ours, float) and np.isnan(ours)
        if isinstance(thesis, str):
            printed, tolerance = thesis, printed_tolerance(thesis)
            rule, thesis = rule or PRINTED_RULE.format(tolerance=tolerance), float(thesis)
            decimals = len(printed.split(".")[1]) if "." in printed else 0
            rounds_to = f"ours rounds to {ours:.{decimals}f}, not {printed}" if not missing else ""
            reason = f"{rounds_to}: {reason}" if reason and rounds_to else (reason or rounds_to)

        def meets(value) -> bool:
            if isinstance(value, float) and np.isnan(value):
                return False
            if bound is not None:
                return value < thesis if bound == "<" else value > thesis
            return tolerance is not None and abs(value - thesis) <= tolerance + 1e-12

        kept = meets(ours)
        if bound is not None:
            difference = "kept" if kept else "not kept"
        else:
            difference = ours - thesis
        if kept:
            reason = ""
            if whole_run is not None and not meets(whole_run):
                reason = (f"holds over the 10 s window of the thesis's figures only: {whole_run:.3g} {unit} over the "
                          "whole run")
        self.rows.append({"claim": claim, "thesis_section": section,
                          "thesis_value": f"{bound} {thesis:g}" if bound else thesis, "ours_value": ours,
                          "unit": unit, "difference": difference,
                          "reason": (why_missing or "no value: the response has no steady state in the window")
                          if missing and reason else reason,
                          "tolerance_rule": rule or (BOUND_RULE if bound else ""),
                          "matches": NOT_MEASURABLE if native_only and missing else ("no" if reason else "yes"),
                          "window": (window or self.window) + (" and the whole 30 s run" if whole_run is not None else "")})

    def holds(self, claim, section, ours: bool, reason: str, rule: str = YES_NO_RULE, window=None):
        """A qualitative claim read as a yes (1) or no (0) from the numbers; ``rule`` says how it is read."""
        self.rows.append({"claim": claim, "thesis_section": section, "thesis_value": 1.0,
                          "ours_value": float(ours), "unit": "1 = yes", "difference": float(ours) - 1.0,
                          "reason": "" if ours else reason, "tolerance_rule": rule, "matches": "yes" if ours else "no",
                          "window": window or self.window})
