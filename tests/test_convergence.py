"""The native plant is converged at its default step: its integration error against the dt -> 0 limit, and the
part of a closed loop's dependence on dt that belongs to the plant (docs/model.md, "Integration")."""

import numpy as np
import pytest

from controllers import make_controller
from harness.flight_points import FlightPoint, point_by_name
from harness.plant.native import NativeBackend
from harness.runner import simulate
from harness.scenarios import scenario_by_name

# between the table's nodes (Mach 0.7 at 30,000 ft): the bilinear lookup is smooth there
OFF_NODE = [FlightPoint(0.7, 30000.0)]


def _open_loop(scenario, dt_s=0.01, substeps=1, duration_s=5.0):
    return simulate(NativeBackend(dt_s=dt_s, substeps=substeps), make_controller("none"), scenario, OFF_NODE,
                    duration_s)[0].data


def test_a_smooth_open_loop_case_converges_with_the_fourth_power_of_the_step():
    """A 1 deg elevator doublet reaches no limit: the error against the 0.00125 s run falls 16-fold per halving."""
    scenario = scenario_by_name("elevator-doublet")
    runs = {dt: _open_loop(scenario, dt) for dt in (0.01, 0.005, 0.0025, 0.00125)}
    fine = runs[0.00125]
    errors = {}
    for dt in (0.01, 0.005, 0.0025):
        every = int(round(dt / 0.00125))
        errors[dt] = {c: np.max(np.abs(runs[dt][c].to_numpy() - fine[c].to_numpy()[::every]))
                      for c in ("q_rad_s", "theta_rad", "alpha_rad", "elevator_rad")}
    for name in errors[0.01]:
        # dt^4 with 0.00125 s as the limit: the ratios are 16 and 16 (1 - 1/256) / (1 - 1/16) = 17
        assert 13.0 < errors[0.01][name] / errors[0.005][name] < 20.0, name
        assert 13.0 < errors[0.005][name] / errors[0.0025][name] < 20.0, name
    peak_q = np.max(np.abs(fine["q_rad_s"]))
    assert errors[0.01]["q_rad_s"] < 1e-5 * peak_q


def test_a_rate_limited_case_converges_more_slowly_but_stays_within_a_thousandth():
    """A 20 deg doublet rides the 60 deg/s rate limit: where a clamp switches RK4's order falls (docs/model.md);
    the default step is still within 0.1 % of the peak of q and of the elevator."""
    scenario = scenario_by_name("elevator-doublet", {"amplitude_deg": 20.0})
    coarse, fine = _open_loop(scenario), _open_loop(scenario, substeps=16)
    for name in ("q_rad_s", "elevator_rad"):
        assert np.max(np.abs(coarse[name] - fine[name])) < 1e-3 * np.max(np.abs(fine[name])), name


@pytest.mark.parametrize("controller", ["smc-pi", "ndi-pi", "do-smc-p"])
def test_a_closed_loop_s_verdicts_do_not_move_with_the_plant_s_step(controller):
    """The q-step at climb with the controller sampling at 100 Hz: integrating the plant in eight RK4 steps per
    sample moves the overshoot by under 0.05 percentage points and the rise time by under a millisecond. (What
    does move with --dt-s is the controller's own sample rate: docs/model.md.)"""
    runs = [simulate(NativeBackend(dt_s=0.01, substeps=n), make_controller(controller), scenario_by_name("q-step"),
                     [point_by_name("climb")])[0].metrics for n in (1, 8)]
    assert abs(runs[0]["overshoot_pct"] - runs[1]["overshoot_pct"]) < 0.05
    assert abs(runs[0]["rise_time_s"] - runs[1]["rise_time_s"]) < 1e-3


def test_substeps_are_refused_outside_one_to_the_limit():
    from harness.errors import HarnessError

    for bad in (0, 2.5, 1000):
        with pytest.raises(HarnessError, match="Substeps .* is not accepted; use a whole number from 1 to"):
            NativeBackend(substeps=bad)


@pytest.mark.slow
def test_no_verdict_moves_when_the_plant_is_integrated_at_half_the_step():
    """The thesis's best designs and its SMC variants at the four points, graded with the plant at one and at two
    RK4 steps per 0.01 s sample: the same verdicts and levels everywhere."""
    from harness.assess.campaigns import backend_factory, run_campaigns
    from harness.assess.grading import grade

    names = ["best-of-each", "smc-four-points", "smc-gain-points"]
    verdicts = ["t72_pass", "sse_pass", "civil_pass", "short_period_level"]
    graded = [grade(names, run_campaigns(names, backend_factory("native", substeps=n)))
              for n in (1, 2)]
    key = ["campaign", "series", "point"]
    one, two = (g.set_index(key)[verdicts].astype(str) for g in graded)
    assert len(one) == len(two) >= 30
    assert one.equals(two.loc[one.index])
