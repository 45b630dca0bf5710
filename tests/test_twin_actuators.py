"""The JSBSim twin's actuators are exact for a command held over a frame (harness.jsbsim.model.filter_sections).

References independent of the generator: scipy's lsim of the continuous actuator with the command held
(zero-order-hold input) against the generated filters flown alone in JSBSim, and scipy's own bilinear
transform of the generated coefficients; the closed loop against the native plant.
"""

import numpy as np
import pytest
from scipy import signal

from harness.flight_points import point_by_name
from harness.jsbsim.backend import JSBSimBackend
from harness.jsbsim.model import STEP_PROPERTY, aircraft_root_for_step, bilinear_preimage, filter_sections, write_aircraft
from harness.plant.actuators import SURFACES, actuator_specs

pytestmark = pytest.mark.jsbsim


def _held_reference(spec, commands, dt_s, fine=40):
    """The continuous actuator's surface at each frame boundary, the command held over each frame (lsim, ZOH input)."""
    t = np.arange(len(commands) * fine + 1) * dt_s / fine
    u = np.r_[np.repeat(commands, fine), commands[-1]]
    _, y, _ = signal.lsim((spec.numerator, spec.denominator), u, t, interp=False)
    return y[::fine]  # y[j]: the surface at frame boundary j (after j commands)


def test_bilinear_preimage_inverts_scipys_bilinear_transform():
    rng = np.random.default_rng(1)
    for degree in (1, 2, 3):
        numerator_z, denominator_z = rng.normal(size=degree + 1), np.poly(rng.uniform(-0.9, 0.9, degree))
        numerator, denominator = bilinear_preimage(numerator_z, denominator_z, 0.01)
        back_num, back_den, _ = signal.cont2discrete((numerator, denominator), 0.01, method="bilinear")
        scale = back_den[0]
        assert np.allclose(np.ravel(back_num) / scale, numerator_z / denominator_z[0], atol=1e-12)
        assert np.allclose(back_den / scale, denominator_z / denominator_z[0], atol=1e-12)


@pytest.mark.parametrize("dt_s", [0.01, 0.005])
def test_sections_through_tustin_equal_the_held_continuous_actuator(dt_s):
    """Each cascade of sections, through scipy's bilinear transform, against lsim at the frame ends."""
    commands = np.random.default_rng(2).normal(size=80)
    for surface, spec in actuator_specs().items():
        y = commands
        for _, numerator, denominator in filter_sections(spec.numerator, spec.denominator, dt_s):
            num_z, den_z, _ = signal.cont2discrete((numerator, denominator), dt_s, method="bilinear")
            y = signal.lfilter(np.ravel(num_z), den_z, y)
        expected = _held_reference(spec, commands, dt_s)[1:]
        assert np.max(np.abs(y - expected)) < 1e-11 * np.max(np.abs(expected)), surface


@pytest.mark.parametrize("dt_s", [0.01, 0.005])
def test_generated_filters_flown_in_jsbsim_equal_the_held_continuous_actuator(tmp_path, dt_s):
    """The generated files flown alone (small commands: no limit acts): the end, start and mean of each frame."""
    write_aircraft(tmp_path / "aircraft" / "b747", dt_s)
    backend = JSBSimBackend(dt_s=dt_s, aircraft_root_dir=tmp_path)
    backend.reset([point_by_name("cruise")])
    fdm = backend._fdms[0]
    assert fdm[STEP_PROPERTY] == dt_s
    commands = np.random.default_rng(3).normal(0.0, 0.003, 60)
    got = {s: [] for s in SURFACES}
    for command in commands:
        for surface in SURFACES:
            fdm[f"fcs/{surface}-cmd-rad"] = command
        fdm.run()
        for surface in SURFACES:
            got[surface].append([fdm[f"fcs/{surface}-{x}-rad"] for x in ("start", "end", "pos")])
    for surface, spec in actuator_specs().items():
        start, end, pos = np.array(got[surface]).T
        y = _held_reference(spec, commands, dt_s)
        scale = np.max(np.abs(y))
        assert np.max(np.abs(end - y[1:])) < 1e-11 * scale, surface
        assert np.max(np.abs(start - y[:-1])) < 1e-11 * scale, surface
        assert np.max(np.abs(pos - 0.5 * (y[:-1] + y[1:]))) < 1e-11 * scale, surface


def test_the_packaged_files_are_for_the_default_step_and_other_steps_get_their_own(tmp_path, monkeypatch):
    from harness.plant.aircraft_data import aircraft_root
    from harness.plant.native import DEFAULT_DT_S

    assert aircraft_root_for_step(DEFAULT_DT_S) == aircraft_root()
    assert f'<property value="{DEFAULT_DT_S!r}">{STEP_PROPERTY}</property>' in (
        aircraft_root() / "aircraft" / "b747" / "Systems" / "b747-fcs.xml").read_text()
    monkeypatch.setenv("B747_HARNESS_CACHE", str(tmp_path))
    root = aircraft_root_for_step(0.005)
    assert root.is_relative_to(tmp_path)
    assert f'<property value="0.005">{STEP_PROPERTY}</property>' in (root / "aircraft/b747/Systems/b747-fcs.xml").read_text()
    assert aircraft_root_for_step(0.005) == root


@pytest.mark.slow
@pytest.mark.parametrize("dt_s", [0.01, 0.005])
def test_pi_smc_overshoot_at_climb_agrees_with_the_native_plant(dt_s, tmp_path, monkeypatch):
    """PI SMC, q step at climb: overshoot within 0.3 points of the native plant's (measured 13.52 against 13.60 %
    at 0.01 s, 12.90 against 12.94 % at 0.005 s; 12.25 and 12.29 % with the former Tustin filters)."""
    monkeypatch.setenv("B747_HARNESS_CACHE", str(tmp_path))
    from controllers import make_controller
    from harness.plant.native import NativeBackend
    from harness.runner import simulate
    from harness.scenarios import scenario_by_name

    point, scenario = point_by_name("climb"), scenario_by_name("q-step")
    native = simulate(NativeBackend(dt_s=dt_s), make_controller("smc-pi"), scenario, [point], 11.0)[0]
    twin = simulate(JSBSimBackend(dt_s=dt_s, aircraft_root_dir=aircraft_root_for_step(dt_s)), make_controller("smc-pi"),
                    scenario, [point], 11.0)[0]
    assert abs(twin.metrics["overshoot_pct"] - native.metrics["overshoot_pct"]) < 0.3
