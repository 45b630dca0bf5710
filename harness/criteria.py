"""Handling-quality criteria, each a plain function with its source.

- Time-domain limits of the thesis's Table 7.2 (MIL-STD-1797A, Class III, Category B, as the thesis
  converted them) and the civil requirements of its section 7.5.
- MIL-F-8785C (5 Nov 1980), Class III: short-period damping (Table IV), CAP with omega_sp and n/alpha
  (Figures 1-3), phugoid (3.2.1.2), roll-mode time constant (Table VII), spiral (Table VIII), Dutch roll
  (Table VI). Numbers from ../shared/notes/handling-qualities.md, read from the standard. The thesis's
  Table 5.1 prints Level-3 short-period damping minima of 0.1 / 0.1 / 0.25 (Cat A / B / C); the standard
  says 0.15 for all three, and the standard is what is implemented.
- A low-order equivalent system q/q_c = K (s + 1/T_theta2) e^(-tau s) / (s^2 + 2 zeta omega s + omega^2)
  fitted to a simulated pitch-rate step (time-domain least squares).
- Gibson's dropback parameters from the attitude response to a pitch-rate pulse. No numeric boundary is
  graded: the tracking chart's edges are known only from course material (low confidence, see the notes).
- C* (3.12) from a simulated time history. No numeric C* envelope was found; it is computed, not graded.

Levels are 1, 2, 3, or 4 for "worse than Level 3".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from harness.metrics import settling_time

CATEGORIES = ("A", "B", "C")
WORSE_THAN_LEVEL_3 = 4

# thesis Table 7.2: upper limits of the pitch-rate step response
TABLE_7_2_LIMITS = {
    "delay_time_s": 2.6,
    "rise_time_s": 5.0,
    "peak_time_s": 5.3,
    "settling_time_5pct_s": 16.7,
    "overshoot_pct": 37.0,
}
# thesis section 7.5, civil requirements (derived from its reference [17])
CIVIL_RISE_TIME_S = 5.0
CIVIL_SETTLING_TIME_S = 20.0  # within 1 % of the demand
CIVIL_OVERSHOOT_PCT = {"above_305_m": 5.0, "below_305_m": 30.0}
CIVIL_CONTROL_ACTIVITY_PCT = 33.0  # mean elevator rate, % of the maximum, moderate turbulence
CIVIL_ALTITUDE_SPLIT_FT = 305.0 / 0.3048


def table_7_2(metrics: dict) -> dict[str, bool | None]:
    """Each Table 7.2 item passed (True), failed (False), or not applicable (None: metric undefined).

    A missing peak time means the response never exceeded the demand: that passes the peak-time limit.
    """
    verdict: dict[str, bool | None] = {}
    for key, limit in TABLE_7_2_LIMITS.items():
        value = metrics.get(key)
        if value is None:
            verdict[key] = True if key == "peak_time_s" and metrics.get("overshoot_pct") == 0.0 else None
        else:
            verdict[key] = value <= limit
    return verdict


def civil_requirements(time_s, response, command_amplitude, altitude_ft: float, rise_time_s, overshoot_pct,
                       control_activity_pct=None) -> dict[str, bool | None]:
    """Section 7.5: rise < 5 s, settling (1 %) < 20 s, overshoot < 5 % above 305 m (30 % below),
    control activity < 33 % of the maximum rate (graded only when measured under moderate turbulence)."""
    y = (np.asarray(response) - response[0]) / command_amplitude
    t = np.asarray(time_s) - time_s[0]
    settle = settling_time(t, y, 0.01)
    overshoot_limit = CIVIL_OVERSHOOT_PCT["above_305_m" if altitude_ft > CIVIL_ALTITUDE_SPLIT_FT else "below_305_m"]
    return {
        "rise_time": None if rise_time_s is None else rise_time_s < CIVIL_RISE_TIME_S,
        "settling_time_1pct": settle is not None and settle < CIVIL_SETTLING_TIME_S,
        "overshoot": None if overshoot_pct is None else overshoot_pct < overshoot_limit,
        "control_activity": None if control_activity_pct is None else control_activity_pct < CIVIL_CONTROL_ACTIVITY_PCT,
    }


def _check_category(category: str) -> None:
    if category not in CATEGORIES:
        raise ValueError(f"flight-phase category {category!r}; accepted: A, B, C")


def _level(checks: list[bool]) -> int:
    """The first level whose check passes (checks for Levels 1, 2, 3 in order)."""
    for level, ok in enumerate(checks, start=1):
        if ok:
            return level
    return WORSE_THAN_LEVEL_3


def short_period_damping_level(zeta: float, category: str) -> int:
    """MIL-F-8785C Table IV, Class III."""
    _check_category(category)
    low1, high1 = (0.30, 2.00) if category == "B" else (0.35, 1.30)
    return _level([low1 <= zeta <= high1, 0.25 <= zeta <= 2.00 if category != "B" else 0.20 <= zeta <= 2.00,
                   zeta >= 0.15])


def cap_level(cap_1_s2: float, omega_sp_rad_s: float, n_alpha_g_rad: float, category: str) -> int:
    """MIL-F-8785C Figures 1-3 (Class III): CAP = omega_sp^2 / (n/alpha) bounds, with the floors on
    omega_sp and n/alpha of Categories A and C."""
    _check_category(category)
    if category == "A":
        return _level([0.28 <= cap_1_s2 <= 3.6 and omega_sp_rad_s >= 1.0,
                       0.16 <= cap_1_s2 <= 10.0 and omega_sp_rad_s >= 0.6, cap_1_s2 >= 0.16])
    if category == "B":
        return _level([0.085 <= cap_1_s2 <= 3.6, 0.038 <= cap_1_s2 <= 10.0, cap_1_s2 >= 0.038])
    return _level([0.16 <= cap_1_s2 <= 3.6 and omega_sp_rad_s >= 0.70 and n_alpha_g_rad >= 2.0,
                   0.096 <= cap_1_s2 <= 10.0 and omega_sp_rad_s >= 0.40 and n_alpha_g_rad >= 1.0,
                   cap_1_s2 >= 0.096])


def short_period_level(zeta: float, omega_rad_s: float, n_alpha: float, category: str) -> int:
    """The worse of the damping level (Table IV) and the CAP level (Figures 1-3)."""
    cap = omega_rad_s**2 / n_alpha
    return max(short_period_damping_level(zeta, category), cap_level(cap, omega_rad_s, n_alpha, category))


def phugoid_level(zeta: float, omega_rad_s: float) -> int:
    """MIL-F-8785C 3.2.1.2: zeta >= 0.04 (Level 1), >= 0 (2), time to double >= 55 s (3)."""
    if zeta >= 0.04:
        return 1
    if zeta >= 0.0:
        return 2
    time_to_double = math.log(2.0) / (-zeta * omega_rad_s)
    return 3 if time_to_double >= 55.0 else WORSE_THAN_LEVEL_3


def roll_mode_level(time_constant_s: float) -> int:
    """MIL-F-8785C Table VII, Class III, all categories: 1.4, 3.0, 10 s."""
    return _level([time_constant_s <= 1.4, time_constant_s <= 3.0, time_constant_s <= 10.0])


def spiral_level(eigenvalue_1_s: float, category: str) -> int:
    """MIL-F-8785C Table VIII: minimum time to double bank 12 s (Cat A, C) or 20 s (B), 8 s, 4 s.
    A stable spiral is Level 1."""
    _check_category(category)
    if eigenvalue_1_s <= 0.0:
        return 1
    time_to_double = math.log(2.0) / eigenvalue_1_s
    return _level([time_to_double >= (20.0 if category == "B" else 12.0), time_to_double >= 8.0,
                   time_to_double >= 4.0])


def dutch_roll_level(zeta: float, omega_rad_s: float, category: str) -> int:
    """MIL-F-8785C Table VI, Class III: minimum zeta, zeta omega and omega per level."""
    _check_category(category)
    first = {"A": (0.19, 0.35), "B": (0.08, 0.15), "C": (0.08, 0.10)}[category]
    return _level([zeta >= first[0] and zeta * omega_rad_s >= first[1] and omega_rad_s >= 0.4,
                   zeta >= 0.02 and zeta * omega_rad_s >= 0.05 and omega_rad_s >= 0.4,
                   zeta >= 0.0 and omega_rad_s >= 0.4])


def n_alpha_g_rad(z_w_1_s: float, u0_fps: float, g_fps2: float) -> float:
    """Normal load factor per angle of attack, n/alpha = -Zw U0 / g (thesis section 3.1.2)."""
    return -z_w_1_s * u0_fps / g_fps2


@dataclass(frozen=True)
class EquivalentSystem:
    """q/q_c = K (s + 1/T_theta2) e^(-tau s) / (s^2 + 2 zeta omega s + omega^2), fitted."""

    gain: float
    t_theta2_s: float
    zeta: float
    omega_rad_s: float
    delay_s: float
    rms_error: float

    def cap(self, n_alpha: float) -> float:
        return self.omega_rad_s**2 / n_alpha


def _loes_step(params, t):
    """Unit-step response of the LOES on the sample times t (from 0), in closed form:
    the residues of K (s + a) / (s (s - p1) (s - p2)), a = 1 / T_theta2, delayed by tau."""
    gain, t_theta2, zeta, omega, delay = params
    a = 1.0 / t_theta2
    root = np.sqrt(complex(zeta * zeta - 1.0))
    if abs(root) < 1e-6:  # critically damped: step just off the double root
        root = 1e-6
    p1, p2 = omega * (-zeta + root), omega * (-zeta - root)
    tau = np.clip(t - delay, 0.0, None)
    y = (gain * a / (omega * omega) + gain * (p1 + a) / (p1 * (p1 - p2)) * np.exp(p1 * tau)
         + gain * (p2 + a) / (p2 * (p2 - p1)) * np.exp(p2 * tau))
    return np.where(t >= delay, y.real, 0.0)


def fit_equivalent_system(time_s, q_normalised, fit_window_s: float = 10.0) -> EquivalentSystem:
    """Least-squares fit of the LOES step response to a pitch-rate step normalised by its command
    (starting at the step), over the first ``fit_window_s`` seconds."""
    t = np.asarray(time_s, float)
    t = t - t[0]
    y = np.asarray(q_normalised, float)
    keep = t <= fit_window_s
    t, y = t[keep], y[keep]

    def residual(p):
        return _loes_step(p, t) - y

    start = np.array([4.0, 1.0, 0.7, 2.0, 0.05])
    lower, upper = [1e-3, 0.05, 0.05, 0.1, 0.0], [1e3, 20.0, 5.0, 20.0, 0.5]
    solution = least_squares(residual, start, bounds=(lower, upper))
    gain, t_theta2, zeta, omega, delay = solution.x
    return EquivalentSystem(float(gain), float(t_theta2), float(zeta), float(omega), float(delay),
                            float(np.sqrt(np.mean(solution.fun**2))))


def delay_level(delay_s: float) -> int:
    """MIL-F-8785C Table XIV: equivalent time delay 0.10, 0.20, 0.25 s."""
    return _level([delay_s <= 0.10, delay_s <= 0.20, delay_s <= 0.25])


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
