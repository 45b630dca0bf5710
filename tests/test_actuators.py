"""The native plant's actuators: the thesis's continuous transfer functions with their limits, integrated with
the airframe (harness.plant.actuators, harness.plant.kernels), against closed-form references."""

import numpy as np
import pytest
from scipy import signal

from harness.errors import HarnessError
from harness.flight_points import point_by_name
from harness.plant.actuators import FOLLOWER_GAIN_RAD_S, actuator_specs, max_step_s
from harness.plant.aircraft_data import read_rudder_limit_schedule
from harness.plant.native import NativeBackend
from harness.state import Surfaces
from harness.units import RAD_PER_DEG

SURFACE_INDEX = {"elevator": 0, "aileron": 1, "rudder": 2}


def _surface_history(surface, commands_rad, dt=0.01, point="cruise", field=None):
    """The surface's deflection at each sample while the plant is commanded ``commands_rad`` (one per step)."""
    backend = NativeBackend(dt_s=dt)
    state = backend.reset([point_by_name(point)])
    column = f"{surface}_rad" if field is None else field
    history = [getattr(state, column)[0]]
    for command in commands_rad:
        demanded = [np.zeros(1), np.zeros(1), np.zeros(1)]
        demanded[SURFACE_INDEX[surface]] = np.array([command])
        state = backend.step(Surfaces(*demanded))
        history.append(getattr(state, column)[0])
    return np.array(history)


@pytest.mark.parametrize("surface", ["elevator", "aileron", "rudder"])
def test_small_step_is_the_continuous_transfer_function(surface):
    """Far from its limits a surface follows its thesis transfer function (7.1)-(7.3) as the continuous system
    does: the samples are scipy's step response to within RK4's error, of order (omega dt)^4 of the amplitude
    for its fastest pole omega."""
    spec = actuator_specs()[surface]
    amplitude = 0.1 * RAD_PER_DEG
    n = 100
    ours = _surface_history(surface, np.full(n, amplitude)) / amplitude
    _, continuous = signal.step((spec.numerator, spec.denominator), T=np.arange(n + 1) * 0.01)
    assert np.max(np.abs(ours - continuous)) < (spec.fastest_pole_rad_s * 0.01) ** 4 / 100
    assert ours[-1] == pytest.approx(1.0, abs=1e-3)  # unity DC gain


def test_small_step_converges_with_the_fourth_power_of_the_step():
    spec = actuator_specs()["elevator"]
    errors = []
    for dt in (0.01, 0.005):
        n = int(round(0.5 / dt))
        ours = _surface_history("elevator", np.full(n, 1e-3), dt=dt) / 1e-3
        _, continuous = signal.step((spec.numerator, spec.denominator), T=np.arange(n + 1) * dt)
        errors.append(np.max(np.abs(ours - continuous)))
    assert errors[0] / errors[1] == pytest.approx(16.0, rel=0.15)


def test_thesis_actuator_data():
    specs = actuator_specs()
    assert specs["elevator"].numerator == (450.0,) and specs["elevator"].denominator == (1.0, 30.0, 450.0)
    assert specs["aileron"].numerator == (-1.77, 399.0)
    assert specs["rudder"].numerator == (12.6, -1185.0, 27350.0)
    assert actuator_specs("ferreres1999")["rudder"].numerator == (2.6, -1185.0, 27350.0)
    for spec in specs.values():
        assert spec.rate_limit_rad_s == pytest.approx(60 * RAD_PER_DEG)
    assert specs["elevator"].position_limit_rad == pytest.approx(35 * RAD_PER_DEG)
    assert specs["aileron"].position_limit_rad == pytest.approx(40 * RAD_PER_DEG)
    assert specs["rudder"].position_limit_rad is None  # scheduled
    with pytest.raises(HarnessError, match="accepted: thesis, ferreres1999"):
        actuator_specs("other")


def test_rate_limit_is_60_deg_per_s():
    response = _surface_history("elevator", np.full(100, 20 * RAD_PER_DEG))
    rates = np.diff(response) / 0.01
    limit = 60 * RAD_PER_DEG
    assert np.max(rates) <= limit * (1 + 1e-12)
    # once the transfer function's output outruns the limit the surface moves at the limit until it nears
    # the command (20 deg at 60 deg/s: a third of a second)
    assert np.allclose(rates[5:25], limit, rtol=1e-12)
    assert response[-1] == pytest.approx(20 * RAD_PER_DEG, rel=1e-6)


def test_the_rate_limited_surface_rejoins_its_transfer_function_at_the_follower_gain():
    """After the limit lets go the gap to the unlimited response closes as exp(-K t) at least."""
    spec = actuator_specs()["elevator"]
    n, dt = 200, 0.01
    command = 20 * RAD_PER_DEG
    limited = _surface_history("elevator", np.full(n, command))
    _, linear = signal.step((spec.numerator, spec.denominator), T=np.arange(n + 1) * dt)
    gap = np.abs(limited - command * linear)
    assert gap[-1] < 1e-6 * command
    assert FOLLOWER_GAIN_RAD_S * dt <= 1.0


def test_command_and_position_are_clipped():
    response = _surface_history("elevator", np.full(300, 50 * RAD_PER_DEG))
    assert np.max(response) == pytest.approx(35 * RAD_PER_DEG, rel=1e-12)
    # the command is clipped before the filter: the filter settles at the limit, so a reversal starts
    # moving back at once (no wind-up dead time)
    reversal = _surface_history("elevator", np.r_[np.full(300, 50 * RAD_PER_DEG), np.full(3, -50 * RAD_PER_DEG)])
    assert reversal[-1] < reversal[-2] < reversal[-3] < 35 * RAD_PER_DEG


def test_rudder_limit_is_scheduled_on_calibrated_airspeed():
    vc_kts, limit_rad = read_rudder_limit_schedule()
    for point in ("approach", "cruise"):
        backend = NativeBackend()
        state = backend.reset([point_by_name(point)])
        for _ in range(300):
            state = backend.step(Surfaces(np.zeros(1), np.zeros(1), np.full(1, 40 * RAD_PER_DEG)))
        expected = np.interp(state.vc_kts, vc_kts, limit_rad)
        assert state.rudder_limit_rad == pytest.approx(expected, rel=1e-12)
        # the clipped command follows the limit as the airspeed moves, the surface follows through its filter
        assert state.rudder_rad <= state.rudder_limit_rad
        assert state.rudder_rad == pytest.approx(expected, rel=5e-3)


def test_actuators_of_a_batch_are_independent():
    commands = Surfaces(np.array([0.02, -0.3]), np.array([0.01, 0.5]), np.array([-0.05, 0.2]))
    points = [point_by_name("climb"), point_by_name("cruise")]
    both, single = NativeBackend(), NativeBackend()
    both.reset(points)
    single.reset(points[1:])
    for _ in range(50):
        a = both.step(commands)
        b = single.step(Surfaces(*(c[1:] for c in commands)))
    assert np.array_equal(a.values[:, 1], b.values[:, 0])


def test_max_step_resolves_the_fastest_pole():
    specs = actuator_specs()
    fastest = max(np.max(np.abs(np.roots(s.denominator))) for s in specs.values())
    assert max_step_s(specs) == pytest.approx(1 / max(fastest, FOLLOWER_GAIN_RAD_S))
    assert 0.019 < max_step_s(specs) < 0.02  # the rudder's 51.3 rad/s pair
