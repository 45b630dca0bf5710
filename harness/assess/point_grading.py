"""The verdicts no flown case gives: the bare aircraft's linear modes at a point and a law's stability margins, graded
on the sheets by harness.specs.grade_values, as rows of the verdicts table (harness.assess.grading)."""

from __future__ import annotations

import math

import pandas as pd

from harness.assess.campaigns import FOUR_POINTS
from harness.assess.grading import LEVEL_SPECS, THESIS_LEVEL_SPECS, VERDICT_COLUMNS, verdict_rows, worst_level
from harness.specs.grade import grade_values, n_alpha_at
from harness.specs.sheet import builtin_sheets


def bare_aircraft_values(point) -> dict:
    """The bare aircraft's modes at a point as the sheets' quantities (the linearised native plant)."""
    from harness.linear import lateral_modes, linearise, longitudinal_modes
    from harness.specs.grade import time_to_double_s

    longitudinal, lateral = linearise(point)
    lon, lat = longitudinal_modes(longitudinal), lateral_modes(lateral)
    sp, ph, dr = lon["short_period"], lon["phugoid"], lat["dutch_roll"]
    n_alpha = n_alpha_at(point)
    return {"loes_zeta": sp["zeta"], "loes_omega_rad_s": sp["omega_rad_s"], "loes_cap_1_s2": sp["omega_rad_s"] ** 2 / n_alpha,
            "n_alpha_g_rad": n_alpha, "phugoid_zeta": ph["zeta"],
            "phugoid_time_to_double_s": time_to_double_s(0.0, ph["zeta"], ph["omega_rad_s"]),
            "roll_time_constant_s": -1.0 / lat["roll"]["eigenvalue_1_s"],
            "spiral_time_to_double_s": time_to_double_s(lat["spiral"]["eigenvalue_1_s"]),
            "dutch_roll_zeta": dr["zeta"], "dutch_roll_omega_rad_s": dr["omega_rad_s"],
            "dutch_roll_zeta_omega_rad_s": dr["zeta"] * dr["omega_rad_s"]}


def open_loop_levels(point_names=FOUR_POINTS, sheets: dict | None = None) -> pd.DataFrame:
    """The bare aircraft's modes at the points (linearised native plant) and their levels on the handling sheet
    (the short period's on the thesis's Table 5.1 beside it)."""
    from harness.flight_points import point_by_name

    sheets = builtin_sheets() if sheets is None else sheets
    rows = []
    for name in point_names:
        values = bare_aircraft_values(point_by_name(name))
        handling = {v.spec: v for v in grade_values(values, sheets["handling"], "linear", name)}
        thesis = {v.spec: v for v in grade_values(values, sheets["thesis"], "linear", name)}
        rows.append({
            "point": name, "category": sheets["handling"].category(name),
            "short_period_zeta": values["loes_zeta"], "short_period_omega_rad_s": values["loes_omega_rad_s"],
            "cap_1_s2": values["loes_cap_1_s2"],
            "short_period_level": worst_level(handling, ("sp_damping", "sp_cap"))[0],
            "phugoid_level": worst_level(handling, ("phugoid_damping", "phugoid_doubling"))[0],
            "dutch_roll_level": worst_level(handling, LEVEL_SPECS["dutch_roll_level"])[0],
            "roll_mode_level": worst_level(handling, LEVEL_SPECS["roll_mode_level"])[0],
            "spiral_level": worst_level(handling, ("spiral",))[0],
            "short_period_level_thesis_table_5_1": worst_level(thesis, THESIS_LEVEL_SPECS)[0],
            "dutch_roll_zeta": values["dutch_roll_zeta"], "dutch_roll_omega_rad_s": values["dutch_roll_omega_rad_s"],
            "roll_time_constant_s": values["roll_time_constant_s"],
        })
    return pd.DataFrame(rows)


def bare_aircraft_verdicts(point_names=FOUR_POINTS, sheets: dict | None = None, backend: str = "native") -> pd.DataFrame:
    """The verdicts table's rows of the bare aircraft (controller "none", series "bare aircraft") on every sheet."""
    from harness.flight_points import point_by_name

    sheets = builtin_sheets() if sheets is None else sheets
    rows = []
    for name in point_names:
        values = bare_aircraft_values(point_by_name(name))
        where = {"controller": "none", "series": "bare aircraft", "point": name, "campaign": "", "backend": backend}
        for sheet in sheets.values():
            rows += verdict_rows(grade_values(values, sheet, "linear", name), sheet, where)
    return pd.DataFrame(rows, columns=VERDICT_COLUMNS)


def margins_verdicts(margins: pd.DataFrame, sheets: dict | None = None, backend: str = "native") -> pd.DataFrame:
    """The verdicts table's rows of the stability margins (margins_table's rows, series "stability margins"): a
    margin beyond the searched range counts as the range's end; a law whose loop fails unaltered fails each at the
    worst margin, with why."""
    from harness.assess.margins import DELAY_LIMIT_S, SEARCH_RANGE_DB

    sheets = builtin_sheets() if sheets is None else sheets
    rows = []
    for record in margins.to_dict("records"):
        def known(key, end):
            value = record.get(key)
            return end if value is None or (isinstance(value, float) and math.isnan(value)) else value

        values = {"gain_margin_upper_db": known("gain_margin_upper_db", SEARCH_RANGE_DB),
                  "gain_margin_lower_db": known("gain_margin_lower_db", -SEARCH_RANGE_DB),
                  "delay_margin_s": known("delay_margin_s", DELAY_LIMIT_S)}
        notes = dict.fromkeys(values, record["note"]) if record.get("note") else None
        where = {"controller": record["controller"], "series": "stability margins", "point": record["point"],
                 "campaign": "", "backend": backend}
        for sheet in sheets.values():
            rows += verdict_rows(grade_values(values, sheet, "margins", record["point"], notes=notes), sheet, where)
    return pd.DataFrame(rows, columns=VERDICT_COLUMNS)
