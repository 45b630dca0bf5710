"""Handling-quality criteria pinned to analytic responses and to the standards' table values."""

import math

import control
import numpy as np
import pytest

from harness.assess import criteria
from harness.assess.equivalent_systems import fit_equivalent_system, fit_roll_mode
from harness.assess.criteria import (
    cap_level,
    civil_requirements,
    delay_level,
    dropback,
    dutch_roll_level,
    phugoid_level,
    roll_mode_level,
    short_period_damping_level,
    spiral_level,
    table_7_2,
)
from harness.metrics import step_metrics


def _second_order(zeta, omega, t):
    _, y = control.step_response(control.tf([omega**2], [1, 2 * zeta * omega, omega**2]), T=t)
    return y


def test_table_7_2_on_second_order_systems():
    t = np.arange(0, 30, 0.01)
    slow = step_metrics(t, _second_order(0.7, 1.0, t), np.ones_like(t), (0.0, 30.0))  # peak 4.4 s
    slower = step_metrics(t, _second_order(0.7, 0.35, t), np.ones_like(t), (0.0, 30.0))
    assert table_7_2(slow).passed and table_7_2(slow).reason == ""
    verdict = table_7_2(slower)
    assert verdict.items["rise_time_ss_s"] is False and verdict.items["settling_time_5pct_ss_s"] is True
    assert not verdict.passed and "rise_time_ss_s" in verdict.reason
    oscillatory = step_metrics(t, _second_order(0.25, 2.0, t), np.ones_like(t), (0.0, 30.0))
    assert oscillatory["overshoot_ss_pct"] == pytest.approx(100 * math.exp(-math.pi * 0.25 / math.sqrt(1 - 0.0625)),
                                                             abs=0.05)
    assert table_7_2(oscillatory).items["overshoot_ss_pct"] is False  # 44 % > 37 %
    overdamped = step_metrics(t, _second_order(1.5, 2.0, t), np.ones_like(t), (0.0, 30.0))
    assert table_7_2(overdamped).items["peak_time_ss_s"] is True  # no peak: nothing to arrive late
    # the thesis's Table 7.2, as printed
    assert criteria.TABLE_7_2_LIMITS == {"delay_time_ss_s": 2.6, "rise_time_ss_s": 5.0, "peak_time_ss_s": 5.3,
                                         "settling_time_5pct_ss_s": 16.7, "overshoot_ss_pct": 37.0}


def test_table_7_2_is_against_the_steady_state_and_the_error_is_its_own_verdict():
    """A well-damped response settling at 0.6 of the demand meets Table 7.2 (its quantities are against
    the steady-state value) and fails the steady-state-error verdict (40 % of the demand)."""
    t = np.arange(0, 30, 0.01)
    m = step_metrics(t, 0.6 * _second_order(0.7, 1.0, t), np.ones_like(t), (0.0, 30.0))
    assert m["rise_time_s"] is None  # never reaches 90 % of the demand
    assert table_7_2(m).passed
    sse = criteria.steady_state_error(m)
    assert not sse.passed and "40" in sse.reason


def test_a_response_drifting_off_its_command_fails_table_7_2():
    """The NDI-P pattern: a good rise, then a drift that leaves no steady state in the window."""
    t = np.arange(0, 30, 0.01)
    y = _second_order(0.7, 3.0, t) * (1.0 + 0.05 * t)  # 1.5 x the demand by 10 s, still climbing
    m = step_metrics(t, y, np.ones_like(t), (0.0, 30.0))
    assert m["rise_time_s"] is not None and m["settled"] is False
    verdict = table_7_2(m)
    assert not verdict.passed and not any(verdict.items.values())
    assert verdict.reason == "no steady state in the window: still moving at its end"
    assert not criteria.steady_state_error(m).passed


def test_civil_requirements():
    t = np.arange(0, 40, 0.01)
    y = _second_order(0.9, 1.0, t)  # overshoot 0.15 %, 1 % settling about 5 s
    m = step_metrics(t, y, np.ones_like(t), (0.0, 40.0))
    verdict = civil_requirements(t, y, 1.0, 36000.0, m["rise_time_s"], m["overshoot_pct"])
    assert verdict.items == {"rise_time": True, "settling_time_1pct": True, "overshoot": True} and verdict.passed
    y = _second_order(0.5, 1.0, t)  # 16 % overshoot: fails above 305 m, passes below
    m = step_metrics(t, y, np.ones_like(t), (0.0, 40.0))
    assert civil_requirements(t, y, 1.0, 36000.0, m["rise_time_s"], m["overshoot_pct"]).items["overshoot"] is False
    assert civil_requirements(t, y, 1.0, 900.0, m["rise_time_s"], m["overshoot_pct"]).items["overshoot"] is True
    assert civil_requirements(t, y, 1.0, 900.0, 1.0, 1.0, control_activity_pct=40.0).items["control_activity"] is False


def test_civil_requirements_fail_a_response_that_never_rises():
    t = np.arange(0, 40, 0.01)
    y = 0.5 * _second_order(0.9, 1.0, t)
    m = step_metrics(t, y, np.ones_like(t), (0.0, 40.0))
    verdict = civil_requirements(t, y, 1.0, 36000.0, m["rise_time_s"], m["overshoot_pct"])
    assert verdict.items["rise_time"] is False and verdict.items["settling_time_1pct"] is False
    assert "never rises" in verdict.reason and "never settles" in verdict.reason


def test_n_alpha_is_the_thesis_fc8_figure():
    """Thesis section 3.1.2: n/alpha = -zw Ue / g = 0.2941 x 672.5 / 32.2 = 6.14 g/rad, with zw the
    w-dot-solved Zw / (1 - Zwdot) of (3.6) (CR-2144 FC8: Zw -0.292, Zwdot 0.00704)."""
    assert criteria.n_alpha_g_rad(-0.292, 0.00704, 672.5, 32.2) == pytest.approx(6.14, abs=0.005)


@pytest.mark.parametrize("zeta, category, standard, thesis", [
    (0.40, "C", 1, 2), (0.30, "C", 2, 3), (0.20, "C", 3, 4), (0.12, "B", 4, 3), (0.12, "A", 4, 3), (0.6, "C", 1, 1),
])
def test_thesis_table_5_1_against_the_standard(zeta, category, standard, thesis):
    """Thesis Table 5.1 as printed (Cat C 0.5-1.3 / 0.35-2 / 0.25; Level 3 of A and B 0.1) against
    MIL-F-8785C Table IV (Cat C 0.35-1.3 / 0.25-2 / 0.15)."""
    assert short_period_damping_level(zeta, category) == standard
    assert short_period_damping_level(zeta, category, "thesis-table-5.1") == thesis


@pytest.mark.parametrize("zeta, category, level", [
    (0.356, "B", 1), (0.25, "B", 2), (0.16, "B", 3), (0.1, "B", 4),  # Table IV, Category B
    (0.32, "A", 2), (0.35, "C", 1), (1.5, "C", 2), (2.5, "C", 3),
])
def test_short_period_damping_levels(zeta, category, level):
    assert short_period_damping_level(zeta, category) == level


@pytest.mark.parametrize("cap, omega, n_alpha, category, level", [
    (0.131, 0.88, 6.14, "B", 1),  # FC8 open loop, thesis Table 3.1 CAP 0.131
    (0.05, 0.5, 5.0, "B", 2), (0.02, 0.3, 5.0, "B", 4), (12.0, 10.0, 8.0, "B", 3),
    (0.5, 0.9, 5.0, "A", 2), (0.5, 1.2, 5.0, "A", 1),
    (0.5, 0.75, 2.5, "C", 1), (0.5, 0.75, 1.5, "C", 2), (0.1, 0.3, 0.5, "C", 3),
])
def test_cap_levels(cap, omega, n_alpha, category, level):
    assert cap_level(cap, omega, n_alpha, category) == level


def test_phugoid_roll_spiral_dutch_roll_and_delay_levels():
    assert phugoid_level(0.0633, 0.078) == 1 and phugoid_level(0.02, 0.05) == 2
    assert phugoid_level(-0.1, 0.1) == 3  # time to double 69 s
    assert phugoid_level(-0.2, 0.1) == 4  # 35 s
    assert [roll_mode_level(tau) for tau in (1.0, 2.0, 5.0, 12.0)] == [1, 2, 3, 4]
    assert spiral_level(-0.01, "B") == 1 and spiral_level(math.log(2) / 25, "B") == 1
    assert spiral_level(math.log(2) / 15, "B") == 2 and spiral_level(math.log(2) / 15, "C") == 1
    assert spiral_level(math.log(2) / 5, "A") == 3 and spiral_level(math.log(2) / 3, "A") == 4
    assert dutch_roll_level(0.1, 2.0, "B") == 1 and dutch_roll_level(0.06, 1.0, "B") == 2
    assert dutch_roll_level(0.06, 0.79, "B") == 3  # FC8 open loop: zeta omega 0.047 < 0.05
    assert dutch_roll_level(0.1, 1.2, "C") == 1 and dutch_roll_level(0.1, 0.3, "C") == 4
    assert [delay_level(d) for d in (0.05, 0.15, 0.22, 0.3)] == [1, 2, 3, 4]
    with pytest.raises(ValueError, match="category"):
        short_period_damping_level(0.5, "D")


def test_equivalent_system_fit_recovers_a_known_system():
    zeta, omega, t_theta2, tau = 0.6, 2.5, 1.2, 0.08
    gain = omega**2 * t_theta2
    t = np.arange(0, 10, 0.01)
    _, y = control.step_response(control.tf([gain, gain / t_theta2], [1, 2 * zeta * omega, omega**2]), T=t)
    fit = fit_equivalent_system(t, np.interp(t - tau, t, y, left=0.0))
    assert fit.zeta == pytest.approx(zeta, rel=1e-4) and fit.omega_rad_s == pytest.approx(omega, rel=1e-4)
    assert fit.t_theta2_s == pytest.approx(t_theta2, rel=1e-4) and fit.delay_s == pytest.approx(tau, abs=1e-4)
    assert fit.cap(6.14) == pytest.approx(omega**2 / 6.14, rel=1e-3)


def test_dropback_of_a_known_transfer_function():
    zeta, omega, t_theta2 = 0.6, 2.5, 1.2
    system = control.tf([omega**2 * t_theta2, omega**2], [1, 2 * zeta * omega, omega**2])
    dt = 0.001
    t = np.arange(0, 40, dt)
    q = control.forced_response(system, T=t, U=np.where(t < 10, 1.0, 0.0)).outputs
    theta = np.concatenate([[0.0], np.cumsum((q[1:] + q[:-1]) / 2) * dt])
    result = dropback(t, q, theta, 10.0)
    assert result["db_over_q_s_s"] == pytest.approx(t_theta2 - 2 * zeta / omega, abs=1e-3)  # 0.72 s
    # peak of (1 + T s) w^2 / (s^2 + 2 z w s + w^2) to a step, from its closed form
    assert result["q_m_over_q_s"] == pytest.approx(float(np.max(control.step_response(system, T=t[t < 10])[1])),
                                                   rel=1e-6)


def test_cstar_blend():
    assert criteria.cstar(1.0, 0.01) == pytest.approx(1.0 + 400.0 / 32.174 * 0.01)


def test_the_equivalent_roll_mode_fit_recovers_a_first_order_response_with_delay():
    t = np.arange(0.0, 10.0001, 0.01)
    y = np.where(t >= 0.12, 0.9 * (1.0 - np.exp(-(t - 0.12) / 0.65)), 0.0)  # K 0.9, T 0.65 s, delay 0.12 s
    time_constant, rms = fit_roll_mode(t, y)
    assert time_constant == pytest.approx(0.65, rel=1e-6) and rms < 1e-9
    assert criteria.roll_mode_level(time_constant) == 1


@pytest.mark.parametrize("params", [(2.0, 1.2, 0.6, 1.5, 0.0833), (1.0, 0.5, 1.5, 3.0, 0.1031),
                                    (3.0, 2.0, 0.2, 1.1, 0.2957), (1.0, 0.8, 1.0002, 2.0, 0.0217)])
def test_the_equivalent_system_s_jacobian_is_its_derivative(params):
    """The fit's closed-form Jacobian against central differences of the step response (delays between samples:
    at a sample the response has a kink), underdamped, overdamped and near critical damping."""
    from harness.assess.equivalent_systems import _loes_jacobian, _loes_step

    t = np.arange(0.0, 10.0001, 0.01)
    p = np.array(params)
    jacobian = _loes_jacobian(p, t)
    for k in range(5):
        h = 1e-6 * max(abs(p[k]), 1e-3)
        step = np.eye(5)[k] * h
        central = (_loes_step(p + step, t) - _loes_step(p - step, t)) / (2 * h)
        assert np.max(np.abs(jacobian[:, k] - central)) < 1e-6 * max(1.0, np.max(np.abs(central))), k


def test_the_equivalent_system_fit_finds_what_scipy_s_finite_differences_find():
    """The same minimum as least_squares with its own finite-difference Jacobian (the reference fit)."""
    from scipy.optimize import least_squares

    from harness.assess.equivalent_systems import _loes_step

    t = np.arange(0.0, 10.0001, 0.01)
    y = _loes_step([2.0, 1.2, 0.6, 1.5, 0.08], t) + 0.01 * np.sin(3 * t)
    ours = fit_equivalent_system(t, y)
    reference = least_squares(lambda p: _loes_step(p, t) - y, [4.0, 1.0, 0.7, 2.0, 0.05],
                              bounds=([1e-3, 0.05, 0.05, 0.1, 0.0], [1e3, 20.0, 5.0, 20.0, 0.5]))
    assert ours.rms_error == pytest.approx(np.sqrt(np.mean(reference.fun ** 2)), rel=1e-6)
    found = (ours.gain, ours.t_theta2_s, ours.zeta, ours.omega_rad_s, ours.delay_s)
    assert np.allclose(found, reference.x, rtol=1e-3)


def test_knife_edges_list_the_values_within_their_margin_of_the_limit():
    """A steady-state error of 2.05 % sits within 0.1 point of the thesis's 2 %, 2.5 % does not; an equivalent
    damping of 1.99 in Category B sits 1 % below MIL-F-8785C Table IV's Level 1 upper limit of 2.0."""
    import pandas as pd

    from harness.assess.knife_edges import knife_edges

    base = {"campaign": "c", "series": "s", "settled": True, "short_period_level": None, "loes_zeta": None,
            "loes_cap_1_s2": None, "loes_omega_rad_s": None, "category": "B"}
    graded = pd.DataFrame([
        {**base, "point": "near", "steady_state_error_pct": -2.05},
        {**base, "point": "far", "steady_state_error_pct": 2.5},
        {**base, "point": "damping", "steady_state_error_pct": 0.0, "short_period_level": 1, "loes_zeta": 1.99,
         "loes_omega_rad_s": 1.5, "loes_cap_1_s2": 1.5 ** 2 / 12.0},
    ])
    edges = knife_edges(graded)
    assert list(edges["point"]) == ["near", "damping"]
    assert edges.iloc[0]["limit"] == 2.0 and edges.iloc[1]["limit"] == "levels 1, 3 within 1 %"
    # the whole run's error, the civil window's figures, the still-moving threshold and a chatter on a band
    more = knife_edges(pd.DataFrame([
        {**base, "point": "whole", "long_steady_state_error_pct": 1.95},
        {**base, "point": "civil", "civil_settling_time_1pct_s": 19.995, "civil_overshoot_pct": 4.95,
         "civil_overshoot_limit_pct": 5.0, "civil_final_error_pct": -1.05},
        {**base, "point": "drift", "drift_band_ratio": 1.08},
        {**base, "point": "chatter", "chatter_pp_pct": 9.0},  # +-4.5 %: within 20 % of the 5 % band
        {**base, "point": "clear", "drift_band_ratio": 1.2, "chatter_pp_pct": 7.0, "civil_overshoot_pct": 4.5,
         "civil_overshoot_limit_pct": 5.0},
    ]))
    assert list(more["point"]) == ["whole", "civil", "civil", "civil", "drift", "chatter"]
    assert list(more["criterion"])[1:4] == ["civil settling_time_1pct_s", "civil overshoot_pct",
                                            "civil: final error on the 1 % band (%)"]


def test_the_civil_window_contains_the_20_s_limit_and_its_dwell():
    """A first-order response whose 1 % settling is 10.4 s in closed form (tau ln 100; its rise tau ln 9 = 4.96 s):
    it has not settled within 10 s of the step, and meets the civil requirement over the civil window (the thesis
    sheet's 20 s limit and its 5 s dwell); a run that ends before the window's end is not graded on it."""

    import pandas as pd

    from harness.flight_points import point_by_name
    from harness.scenarios import scenario_by_name
    from harness.specs import Case, builtin_sheets, grade_case
    from harness.specs.grade import window_of

    thesis = builtin_sheets()["thesis"]
    scenario = scenario_by_name("q-step")
    tau_s = 10.4 / math.log(100.0)
    amplitude = scenario.amplitude_rad()

    def case(duration_s):
        t = np.arange(0.0, duration_s + 1e-9, 0.01)
        q = np.where(t >= 1.0, amplitude * (1.0 - np.exp(-(t - 1.0) / tau_s)), 0.0)
        zero = np.zeros_like(t)
        data = pd.DataFrame({"time_s": t, "q_rad_s": q, "q_cmd_rad_s": np.where(t >= 1.0, amplitude, 0.0),
                             "elevator_rad": zero, "alpha_rad": zero, "beta_rad": zero})
        return Case(data, scenario, point_by_name("cruise"), "cruise")

    civil = ["civil_rise_time", "civil_settling_time", "civil_overshoot"]
    assert window_of(thesis.specs["civil_settling_time"], thesis, case(30.0)) == (
        1.0, 1.0 + criteria.CIVIL_SETTLING_TIME_S + criteria.CIVIL_DWELL_S)
    whole = {v.spec: v for v in grade_case(case(30.0), thesis.subset(civil))}
    assert all(v.verdict == "pass" for v in whole.values())
    assert whole["civil_settling_time"].value == pytest.approx(10.4, abs=0.01)
    ten_s = {v.spec: v.verdict for v in grade_case(case(30.0), thesis.subset(civil, "campaign"))}
    assert ten_s == {"civil_rise_time": "pass", "civil_settling_time": "fail", "civil_overshoot": "pass"}
    short = grade_case(case(11.0), thesis.subset(civil))
    assert {v.verdict for v in short} == {"not-graded"} and "before this spec's window ends" in short[0].reason


@pytest.mark.parametrize(("printed", "tolerance"), [("2", 0.5), ("1.5", 0.05), ("0.356", 0.0005), ("0.0633", 0.00005),
                                                    ("-0.5", 0.05), ("10", 0.5)])
def test_a_printed_value_matches_within_half_a_unit_of_its_last_digit(printed, tolerance):
    from harness.assess.claims import printed_tolerance

    assert printed_tolerance(printed) == pytest.approx(tolerance)
    # what rounds to the printed value at its precision, and no more
    value, decimals = float(printed), len(printed.split(".")[1]) if "." in printed else 0
    shown = f"{value:.{decimals}f}"
    assert f"{value + 0.99 * tolerance:.{decimals}f}" == f"{value - 0.99 * tolerance:.{decimals}f}" == shown
    assert f"{value + 1.01 * tolerance:.{decimals}f}" != shown
