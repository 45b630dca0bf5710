"""Handling-quality criteria as plain functions, each a reading of a specification sheet (harness/specs/sheets):
every number they grade by is the sheet's, judged by harness.specs.judge, so that these functions, the assessment,
the tuning and the clearance give one verdict.

- The thesis's Table 7.2, steady-state error and civil requirements (7.5): the thesis sheet (``table_7_2``,
  ``steady_state_error``, ``civil_requirements``). Every item of a verdict must be evaluated and met: a metric that
  does not exist because the response failed (no rise, no steady state) fails its item, with the reason.
- MIL-F-8785C (5 Nov 1980), Class III: short-period damping (Table IV), CAP with omega_sp and n/alpha (Figures
  1-3), equivalent delay (Table XIV), phugoid (3.2.1.2), roll mode (Table VII), spiral (Table VIII), Dutch roll
  (Table VI): the handling sheet. The thesis's Table 5.1 prints short-period damping minima that differ from the
  standard (Category C 0.5 / 0.35 / 0.25 for Levels 1 / 2 / 3 where the standard has 0.35 / 0.25 / 0.15; Level 3
  of A and B 0.1 for 0.15): the thesis sheet grades them, the handling sheet the standard.
- Gibson's dropback parameters from the attitude response to a pitch-rate pulse, and C* (3.12) as a time history:
  computed, not graded (no boundary with a primary source; ../shared/notes).

Levels are 1, 2, 3, or 4 for "worse than Level 3" (MIL-F-8785C has no Level 4: the report writes "worse than
Level 3").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harness.assess.equivalent_systems import (  # noqa: F401  the fits, importable from here as before
    EquivalentSystem, fit_equivalent_system, fit_roll_mode,
)
from harness.metrics import ResponseRules, final_mean
from harness.specs.judge import PEAK_RULE, level_array  # noqa: F401  PEAK_RULE importable from here as before
from harness.specs import grade as _grade
from harness.specs.sheet import CATEGORIES, builtin_sheets

WORSE_THAN_LEVEL_3 = 4
n_alpha_g_rad = _grade.n_alpha_g_rad  # the formula, importable from here as before
_THESIS, _HANDLING = builtin_sheets()["thesis"], builtin_sheets()["handling"]
# the thesis sheet's items of each verdict: metric (or civil item) -> spec
TABLE_7_2_SPECS = {"delay_time_ss_s": "t72_delay_time", "rise_time_ss_s": "t72_rise_time",
                   "peak_time_ss_s": "t72_peak_time", "settling_time_5pct_ss_s": "t72_settling_time",
                   "overshoot_ss_pct": "t72_overshoot"}
CIVIL_SPECS = {"rise_time": "civil_rise_time", "settling_time_1pct": "civil_settling_time",
               "overshoot": "civil_overshoot", "control_activity": "civil_control_activity"}


def _limit(spec_id: str) -> float:
    return float(_THESIS.specs[spec_id].boundaries["limit"])


# the thesis sheet's limits, under the names the rest of the harness quotes them by
TABLE_7_2_LIMITS = {metric: _limit(spec) for metric, spec in TABLE_7_2_SPECS.items()}
STEADY_STATE_ERROR_LIMIT_PCT = _limit("steady_state_error")
CIVIL_RISE_TIME_S = _limit("civil_rise_time")
CIVIL_SETTLING_TIME_S = _limit("civil_settling_time")  # within 1 % of the demand
CIVIL_DWELL_S = _THESIS.constant("civil_dwell_s")
CIVIL_WINDOW_S = CIVIL_SETTLING_TIME_S + CIVIL_DWELL_S
CIVIL_CONTROL_ACTIVITY_PCT = _limit("civil_control_activity")  # mean elevator rate, % of the maximum
# the response each civil item is defined for (7.5) and the one graded; the thesis grades its pitch-rate laws'
# q responses against the overshoot item (7.7, 9.6.1) and flies no attitude command: rise and settling are
# graded on the commanded rate too
CIVIL_ITEMS_DEFINED_FOR = {"rise_time": "pitch-attitude tracking", "settling_time_1pct": "pitch-attitude tracking",
                           "overshoot": "any control variable", "control_activity": "the elevator under moderate turbulence"}


@dataclass(frozen=True)
class Verdict:
    """A set of criteria, each met (True) or not (False), and why the ones not met failed."""

    items: dict[str, bool]
    reasons: tuple[str, ...]
    values: dict[str, float | None] = field(default_factory=dict)  # the figures graded, where a caller wants them

    @property
    def passed(self) -> bool:
        return all(self.items.values())

    @property
    def reason(self) -> str:
        return "; ".join(self.reasons)


def _verdict(items: dict, sheet, figures: dict, metrics: dict | None, altitude_ft=None) -> Verdict:
    """The sheet's specs ``items`` (item -> spec) judged on ``figures`` (the spec's quantity -> value)."""
    from harness.specs.grade import judge_metric

    judged = {item: judge_metric(sheet.specs[spec], sheet, figures.get(sheet.specs[spec].quantity), metrics, "B",
                                 altitude_ft) for item, spec in items.items()}
    reasons = tuple(dict.fromkeys(v.reason for v in judged.values() if not v.passed and v.reason))
    return Verdict({item: v.passed for item, v in judged.items()}, reasons)


def passes_by_peak_rule(metrics: dict) -> bool:
    """Whether a Table 7.2 pass rests on PEAK_RULE: no distinct peak, and the time of the maximum (python-control's
    PeakTime) later than the tp limit."""
    tp = metrics.get("time_of_maximum_s")
    return (bool(metrics.get("settled")) and metrics.get("peak_time_ss_s") is None and tp is not None
            and tp > TABLE_7_2_LIMITS["peak_time_ss_s"] and table_7_2(metrics).passed)


def table_7_2(metrics: dict, sheet=None) -> Verdict:
    """Thesis Table 7.2 on the steady-state-relative metrics (the thesis sheet's t72 specs): every item must be
    evaluated and met. Without a steady state in the window (``settled`` false) every item fails; with one, an
    item whose metric does not exist fails, except the peak time of a response without a distinct peak (PEAK_RULE)."""
    return _verdict(TABLE_7_2_SPECS, sheet or _THESIS, metrics, metrics)


def steady_state_error(metrics: dict, sheet=None) -> Verdict:
    """|steady-state error| against the demand within its limit (thesis 9.5, 9.6.1), in a window where the response
    has a steady state, and its chatter within that band too (the thesis sheet's steady_state_error)."""
    return _verdict({"steady_state_error": "steady_state_error"}, sheet or _THESIS, metrics, metrics)


def civil_overshoot_limit_pct(altitude_ft: float, boundaries: dict | None = None) -> float:
    """Section 7.5's overshoot limit at an altitude (the thesis sheet's civil_overshoot): 5 % above 305 m, 30 % below."""
    bounds = boundaries or _THESIS.specs["civil_overshoot"].boundaries
    return float(bounds["limit_below"] if altitude_ft <= bounds["below_altitude_ft"] else bounds["limit"])


def civil_requirements(time_s, response, command_amplitude, altitude_ft: float, rise_time_s, overshoot_pct,
                       control_activity_pct=None, sheet=None) -> Verdict:
    """Section 7.5, against the demand (the thesis sheet's civil specs): rise < 5 s, settling (1 %) < 20 s, overshoot
    < 5 % above 305 m (30 % below), and control activity < 33 % of the maximum rate (an item only when measured
    under moderate turbulence). A response that never rises to 90 % of the demand or never settles fails."""
    from harness.specs.grade import settling_1pct_s

    sheet = sheet or _THESIS
    rules = ResponseRules.of(sheet)
    y = (np.asarray(response) - response[0]) / command_amplitude
    t = np.asarray(time_s) - time_s[0]
    settle = settling_1pct_s(t, y, rules)
    items = {k: v for k, v in CIVIL_SPECS.items() if k != "control_activity" or control_activity_pct is not None}
    figures = {"rise_time_s": rise_time_s, "settling_time_1pct_s": settle, "overshoot_pct": overshoot_pct,
               "control_activity_pct": control_activity_pct}
    verdict = _verdict(items, sheet, figures, None, altitude_ft)
    values = {"rise_time_s": rise_time_s, "settling_time_1pct_s": settle, "overshoot_pct": overshoot_pct,
              "overshoot_limit_pct": civil_overshoot_limit_pct(altitude_ft, sheet.specs["civil_overshoot"].boundaries),
              "final_error_pct": (1.0 - final_mean(y, rules)) * 100.0}
    return Verdict(verdict.items, verdict.reasons, values)


def _check_category(category: str) -> None:
    if category not in CATEGORIES:
        raise ValueError(f"flight-phase category {category!r}; accepted: A, B, C")


def _level(sheet, spec_ids, values: dict, category: str):
    """The worst level the sheet's specs ``spec_ids`` give ``values`` (quantity -> figure, or arrays of them: a
    chart's grid) in ``category`` (harness.specs.judge.level_array)."""
    _check_category(category)
    levels = np.maximum.reduce([level_array(sheet.specs[i], values[sheet.specs[i].quantity], category, values)
                                for i in spec_ids])
    return int(levels) if levels.ndim == 0 else levels


def short_period_damping_level(zeta: float, category: str, table: str = "MIL-F-8785C") -> int:
    """MIL-F-8785C Table IV, Class III, the handling sheet's (``table="thesis-table-5.1"``: the thesis sheet's, its
    printed minima)."""
    sheet = _THESIS if table == "thesis-table-5.1" else _HANDLING
    return _level(sheet, ("sp_damping",), {"loes_zeta": zeta}, category)


def cap_level(cap_1_s2: float, omega_sp_rad_s: float, n_alpha_g_rad: float, category: str) -> int:
    """MIL-F-8785C Figures 1-3 (Class III): CAP = omega_sp^2 / (n/alpha) bounds, with the floors on omega_sp and
    n/alpha of Categories A and C (the sheets' sp_cap)."""
    return _level(_HANDLING, ("sp_cap",), {"loes_cap_1_s2": cap_1_s2, "loes_omega_rad_s": omega_sp_rad_s,
                                            "n_alpha_g_rad": n_alpha_g_rad}, category)


def short_period_level(zeta: float, omega_rad_s: float, n_alpha: float, category: str,
                       damping_table: str = "MIL-F-8785C") -> int:
    """The worse of the damping level (Table IV) and the CAP level (Figures 1-3)."""
    cap = np.asarray(omega_rad_s) ** 2 / n_alpha
    levels = np.maximum(short_period_damping_level(zeta, category, damping_table),
                        cap_level(cap, omega_rad_s, n_alpha, category))
    return int(levels) if np.ndim(levels) == 0 else levels


def phugoid_level(zeta: float, omega_rad_s: float) -> int:
    """MIL-F-8785C 3.2.1.2: zeta >= 0.04 (Level 1), >= 0 (2), time to double >= 55 s (3)."""
    from harness.specs.grade import time_to_double_s

    values = {"phugoid_zeta": zeta, "phugoid_time_to_double_s": time_to_double_s(0.0, zeta, omega_rad_s)}
    return _level(_HANDLING, ("phugoid_damping", "phugoid_doubling"), values, "B")


def roll_mode_level(time_constant_s: float) -> int:
    """MIL-F-8785C Table VII, Class III, all categories: 1.4, 3.0, 10 s."""
    return _level(_HANDLING, ("roll_mode",), {"roll_time_constant_s": time_constant_s}, "B")


def spiral_level(eigenvalue_1_s: float, category: str) -> int:
    """MIL-F-8785C Table VIII: minimum time to double bank 12 s (Cat A, C) or 20 s (B), 8 s, 4 s.
    A stable spiral is Level 1."""
    from harness.specs.grade import time_to_double_s

    return _level(_HANDLING, ("spiral",), {"spiral_time_to_double_s": time_to_double_s(eigenvalue_1_s)}, category)


def dutch_roll_level(zeta: float, omega_rad_s: float, category: str) -> int:
    """MIL-F-8785C Table VI, Class III: minimum zeta, zeta omega and omega per level."""
    values = {"dutch_roll_zeta": zeta, "dutch_roll_omega_rad_s": omega_rad_s,
              "dutch_roll_zeta_omega_rad_s": zeta * omega_rad_s}
    return _level(_HANDLING, ("dutch_roll_zeta", "dutch_roll_zeta_omega", "dutch_roll_omega"), values, category)


def delay_level(delay_s: float) -> int:
    """MIL-F-8785C Table XIV: equivalent time delay 0.10, 0.20, 0.25 s."""
    return _level(_HANDLING, ("sp_delay",), {"loes_delay_s": delay_s}, "B")


def dropback(time_s, q_rad_s, theta_rad, release_s: float) -> dict[str, float]:
    """Gibson's parameters from a pitch-rate pulse released at ``release_s``: q_m/q_s (peak over steady
    pitch rate during the hold) and DB/q_s (attitude at release minus final attitude, over q_s; positive
    means the attitude drops back). For the LOES, DB/q_s = T_theta2 - 2 zeta / omega exactly.
    Not graded: no numeric boundary with a primary source (module docstring)."""
    t, q, theta = (np.asarray(a, float) for a in (time_s, q_rad_s, theta_rad))
    hold = t < release_s
    last_second = hold & (t >= release_s - 1.0)
    q_s = float(np.mean(q[last_second]))
    theta_release = float(np.interp(release_s, t, theta))
    return {
        "q_m_over_q_s": float(np.max(q[hold]) / q_s),
        "db_over_q_s_s": float((theta_release - theta[-1]) / q_s),
    }


def cstar(nz_pilot_g, q_rad_s, crossover_velocity_fps: float = 400.0, g_fps2: float = 32.174):
    """C* = n_z,pilot + (V_co / g) q, thesis (3.12), as a time history (g units)."""
    return np.asarray(nz_pilot_g) + crossover_velocity_fps / g_fps2 * np.asarray(q_rad_s)
