"""Verdicts that sit on their limit: the graded values within a stated small margin of the limit they are
judged against, where another step, window or backend could tip them (docs/assessment.md). The margins:
0.01 s for a time, 0.1 percentage points for a percentage (over the campaign's window, the whole run and the
civil window), 10 % of the still-moving test's threshold, 20 % of a band a chattering response's half peak to
peak is judged against (the amplitude of a sign-function SMC's chatter is the chaotic part of it: 5.6-6.2 % at
dt 0.01 / 0.005, 9.1-10.1 % native / JSBSim for the same runs), and for the short-period level a 1 % change of
the equivalent damping or CAP that changes the level."""

from __future__ import annotations

import math

import pandas as pd

from harness.assess import criteria
from harness.metrics import SETTLED_BAND

TIME_MARGIN_S = 0.01
PERCENT_MARGIN = 0.1
LEVEL_MARGIN = 0.01  # relative, on the equivalent system's damping and CAP
DRIFT_MARGIN = 0.1  # relative, on metrics.drift_band_ratio's threshold of 1
CHATTER_MARGIN = 0.2  # relative, on the band a chattering response's half peak to peak is judged against
# the bands a response's chatter is judged against (% of the demand): the steady-state test's, the
# steady-state error's, the civil settling's
CHATTER_BANDS_PCT = {"steady state (5 % band)": 100.0 * SETTLED_BAND,
                     "steady-state error": criteria.STEADY_STATE_ERROR_LIMIT_PCT, "civil 1 % settling": 1.0}


def _present(value) -> bool:
    return value is not None and not (isinstance(value, float) and math.isnan(value))


def _near(value, limit: float, margin: float) -> bool:
    return _present(value) and abs(value - limit) <= margin


def _level_edge(where: dict, level, zeta: float, omega_rad_s: float, cap: float, category: str) -> list[dict]:
    """The short-period level's row when a change of LEVEL_MARGIN in the damping or the CAP changes it."""
    n_alpha = omega_rad_s ** 2 / cap
    tipped = {criteria.short_period_level(zeta * (1 + dz), math.sqrt(cap * (1 + dc) * n_alpha), n_alpha, category)
              for dz in (-LEVEL_MARGIN, 0.0, LEVEL_MARGIN) for dc in (-LEVEL_MARGIN, 0.0, LEVEL_MARGIN)}
    if len(tipped) == 1:
        return []
    return [{**where, "criterion": "short-period level", "value": int(level),
             "limit": f"levels {', '.join(str(v) for v in sorted(tipped))} within 1 %"}]


def knife_edges(graded: pd.DataFrame, bare: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per graded value within its margin of its limit: campaign, series, point, criterion, value,
    limit; with ``bare`` (point_grading.open_loop_levels) the bare aircraft's short-period levels too."""
    rows = []
    for r in ([] if bare is None else bare.to_dict("records")):
        rows += _level_edge({"campaign": "bare aircraft", "series": "", "point": r["point"]}, r["short_period_level"],
                            r["short_period_zeta"], r["short_period_omega_rad_s"], r["cap_1_s2"], r["category"])
    for r in graded.to_dict("records"):
        where = {"campaign": r["campaign"], "series": r["series"], "point": r["point"]}
        for key, limit in criteria.TABLE_7_2_LIMITS.items():
            margin = PERCENT_MARGIN if key.endswith("_pct") else TIME_MARGIN_S
            if _near(r.get(key), limit, margin):
                rows.append({**where, "criterion": f"Table 7.2 {key}", "value": r[key], "limit": limit})
        for column, label in (("steady_state_error_pct", "steady-state error (%)"),
                              ("long_steady_state_error_pct", "steady-state error over the whole run (%)")):
            error = r.get(column)
            if _present(error) and _near(abs(error), criteria.STEADY_STATE_ERROR_LIMIT_PCT, PERCENT_MARGIN):
                rows.append({**where, "criterion": label, "value": abs(error),
                             "limit": criteria.STEADY_STATE_ERROR_LIMIT_PCT})
        for key, limit, margin in (("civil_rise_time_s", criteria.CIVIL_RISE_TIME_S, TIME_MARGIN_S),
                                   ("civil_settling_time_1pct_s", criteria.CIVIL_SETTLING_TIME_S, TIME_MARGIN_S),
                                   ("civil_overshoot_pct", r.get("civil_overshoot_limit_pct"), PERCENT_MARGIN)):
            if _present(limit) and _near(r.get(key), limit, margin):
                rows.append({**where, "criterion": f"civil {key[6:]}", "value": r[key], "limit": limit})
        if _present(r.get("civil_final_error_pct")) and _near(abs(r["civil_final_error_pct"]), 1.0, PERCENT_MARGIN):
            rows.append({**where, "criterion": "civil: final error on the 1 % band (%)",
                         "value": abs(r["civil_final_error_pct"]), "limit": 1.0})
        if _near(r.get("drift_band_ratio"), 1.0, DRIFT_MARGIN):
            rows.append({**where, "criterion": "still moving (drift over the 5 % band)", "value": r["drift_band_ratio"],
                         "limit": 1.0})
        chatter_pp = r.get("chatter_pp_pct")
        for band_name, band in CHATTER_BANDS_PCT.items():
            if _near(chatter_pp, 2.0 * band, 2.0 * band * CHATTER_MARGIN):
                rows.append({**where, "criterion": f"chatter (half peak to peak, %) on the {band_name}",
                             "value": chatter_pp / 2.0, "limit": band})
        level, zeta, cap = r.get("short_period_level"), r.get("loes_zeta"), r.get("loes_cap_1_s2")
        if _present(level) and zeta and cap:
            rows += _level_edge(where, level, zeta, r["loes_omega_rad_s"], cap, r["category"])
    return pd.DataFrame(rows, columns=["campaign", "series", "point", "criterion", "value", "limit"])
