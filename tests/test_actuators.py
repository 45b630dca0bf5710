import numpy as np
import pytest
from scipy import signal

from harness.plant.actuators import Actuator, ActuatorBank, Surfaces, TustinFilter, actuator_specs, max_step_s
from harness.errors import HarnessError
from harness.units import RAD_PER_DEG

DT = 0.01


def _step_response(spec, amplitude_rad, n_steps, dt=DT, limit_rad=None):
    actuator = Actuator(spec, dt, 1)
    limit = np.array([spec.position_limit_rad if limit_rad is None else limit_rad])
    return np.array([actuator.step(np.array([amplitude_rad]), limit)[0] for _ in range(n_steps)])


@pytest.mark.parametrize("surface", ["elevator", "aileron", "rudder"])
def test_small_step_is_the_bilinear_discretisation_of_the_thesis_transfer_function(surface):
    spec = actuator_specs()[surface]
    amplitude = 0.1 * RAD_PER_DEG  # far below the rate limit
    ours = _step_response(spec, amplitude, 200, limit_rad=0.5)
    num_d, den_d, _ = signal.cont2discrete((spec.numerator, spec.denominator), DT, method="bilinear")
    _, expected = signal.dlsim((num_d.ravel(), den_d, DT), np.full(200, amplitude))
    assert np.allclose(ours, expected.ravel(), rtol=0, atol=1e-12 * amplitude + 1e-16)


@pytest.mark.parametrize("surface", ["elevator", "aileron", "rudder"])
def test_small_step_converges_to_the_continuous_response(surface):
    spec = actuator_specs()[surface]
    amplitude = 0.1 * RAD_PER_DEG
    errors = []
    for dt in (0.005, 0.0025):
        n = int(round(1.0 / dt))
        ours = _step_response(spec, amplitude, n, dt=dt, limit_rad=0.5) / amplitude
        _, continuous = signal.step((spec.numerator, spec.denominator), T=np.arange(n) * dt)
        errors.append(np.max(np.abs(ours - continuous)))
        assert ours[-1] == pytest.approx(1.0, abs=2e-3)  # unity DC gain
    # Tustin sampled at the step acts like the continuous response shifted by half a step: the
    # error falls about in proportion to the step (x1.7 for the rudder, whose numerator reaches
    # the output at once)
    assert errors[1] < 0.015
    assert errors[0] / errors[1] > 1.6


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
    spec = actuator_specs()["elevator"]
    response = _step_response(spec, 20 * RAD_PER_DEG, 100)
    rates = np.diff(response) / DT
    assert np.max(rates) == pytest.approx(60 * RAD_PER_DEG, rel=1e-9)
    # after the first sample the surface moves at the limit until it nears the command
    assert np.allclose(rates[1:20], 60 * RAD_PER_DEG, rtol=1e-9)


def test_command_and_position_are_clipped():
    spec = actuator_specs()["elevator"]
    response = _step_response(spec, 50 * RAD_PER_DEG, 300)
    assert np.max(response) == pytest.approx(35 * RAD_PER_DEG, rel=1e-12)
    # the command is clipped before the filter: the filter settles at the limit, so a reversal
    # starts moving back at once (no wind-up dead time)
    actuator = Actuator(spec, DT, 1)
    limit = np.array([spec.position_limit_rad])
    for _ in range(300):
        actuator.step(np.array([50 * RAD_PER_DEG]), limit)
    first = actuator.step(np.array([-50 * RAD_PER_DEG]), limit)[0]
    second = actuator.step(np.array([-50 * RAD_PER_DEG]), limit)[0]
    assert second < first < 35 * RAD_PER_DEG


def test_rudder_limit_is_scheduled_on_calibrated_airspeed():
    bank = ActuatorBank(DT, 3)
    vc = np.array([100.0, 255.0, 400.0])
    limits = bank.limits(vc)
    schedule = bank.rudder_limit
    assert np.allclose(limits.rudder_rad, np.interp(vc, schedule.vc_kts, schedule.limit_rad))
    big = np.full(3, 40 * RAD_PER_DEG)
    zeros = np.zeros(3)
    for _ in range(300):
        positions = bank.step(Surfaces(zeros, zeros, big), vc)
    assert np.allclose(positions.rudder_rad, limits.rudder_rad, rtol=1e-9)


def test_filter_reset_starts_at_its_input():
    spec = actuator_specs()["rudder"]
    f = TustinFilter(spec.numerator, spec.denominator, DT, 2)
    f.reset(np.array([0.1, -0.2]))
    for _ in range(5):
        y = f.step(np.array([0.1, -0.2]))
    assert np.allclose(y, [0.1, -0.2], atol=1e-14)


def test_batch_cases_are_independent():
    bank = ActuatorBank(DT, 2)
    single = ActuatorBank(DT, 1)
    vc = np.array([255.0, 255.0])
    cmd = Surfaces(np.array([0.02, -0.3]), np.array([0.01, 0.5]), np.array([-0.05, 0.2]))
    for _ in range(50):
        both = bank.step(cmd, vc)
        one = single.step(Surfaces(*(c[1:] for c in cmd)), vc[1:])
    for a, b in zip(both, one):
        assert a[1] == pytest.approx(b[0], rel=1e-13, abs=1e-16)


def test_max_step_resolves_the_fastest_pole():
    specs = actuator_specs()
    fastest = max(np.max(np.abs(np.roots(s.denominator))) for s in specs.values())
    assert max_step_s(specs) == pytest.approx(1 / fastest)
    assert 0.019 < max_step_s(specs) < 0.02  # the rudder's 51.3 rad/s pair
