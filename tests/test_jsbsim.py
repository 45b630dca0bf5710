"""The JSBSim twin: generated files, actuators, trim, the cross-check and the scripts."""

import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from controllers import make_controller
from controllers.base import Controller
from harness.plant.actuators import Surfaces, actuator_specs
from harness.plant.aircraft_data import DERIVATIVES, aircraft_dir, aircraft_root, default_schedule
from harness.jsbsim.crosscheck import DEFAULT_CLOSED_LOOP, DEFAULT_POINTS, DEFAULT_SCENARIOS, compare_results, crosscheck
from harness.errors import HarnessError
from harness.flight_points import THESIS_POINTS, point_by_name, reference_condition
from harness.jsbsim.backend import JSBSimBackend
from harness.jsbsim.model import AIRCRAFT_FILE, FCS_FILE, aircraft_xml, fcs_xml
from harness.jsbsim.properties import DERIVATIVE_PROPERTY
from harness.jsbsim.scripts import init_file_name, init_xml, script_path, script_xml
from harness.plant.native import NativeBackend
from harness.runner import simulate
from harness.scenarios import scenario_by_name
from harness.jsbsim.replay import check_script
from harness.units import RAD_PER_DEG
from jsbsim_fcs import DiscreteActuator  # tests/jsbsim_fcs.py

pytestmark = pytest.mark.jsbsim
REPO = Path(__file__).resolve().parents[1]


def _tables(path):
    """Breakpoints and values of every derivative table of the aircraft file, parsed back."""
    tables = {}
    for function in ET.parse(path).getroot().iter("function"):
        name = function.get("name", "")
        if not name.startswith(DERIVATIVE_PROPERTY.format("")):
            continue
        rows = [line.split() for line in function.find("table/tableData").text.strip().splitlines()]
        altitudes = np.array([float(x) for x in rows[0]])
        mach = np.array([float(r[0]) for r in rows[1:]])
        values = np.array([[float(x) for x in r[1:]] for r in rows[1:]])
        tables[name.rsplit("/", 1)[1]] = (mach, altitudes, values)
    return tables


def test_xml_tables_equal_the_data_bit_for_bit():
    schedule = default_schedule()
    tables = _tables(aircraft_dir() / AIRCRAFT_FILE)
    assert set(tables) == set(DERIVATIVES)
    for name, (mach, altitudes, values) in tables.items():
        assert np.array_equal(mach, schedule.mach), name
        assert np.array_equal(altitudes, schedule.altitude_ft), name
        assert np.array_equal(values, schedule.values[:, :, schedule.index(name)]), name


def test_generated_files_are_up_to_date():
    """One source of truth: regenerate with python -m harness.jsbsim.model / harness.jsbsim.scripts."""
    assert (aircraft_dir() / AIRCRAFT_FILE).read_text() == aircraft_xml()
    assert (aircraft_dir() / FCS_FILE).read_text() == fcs_xml()
    for name in THESIS_POINTS:
        assert (aircraft_dir() / f"{init_file_name(name)}.xml").read_text() == init_xml(name)
        assert script_path(name).read_text() == script_xml(name)


def test_repository_root_is_a_jsbsim_root():
    assert (aircraft_root() / "aircraft" / "b747" / "b747.xml").is_file()
    backend = JSBSimBackend()
    state = backend.reset([point_by_name("cruise")])
    assert state.mach[0] == pytest.approx(0.85, abs=1e-5)


class _Steps(Controller):
    name = "steps"

    def __init__(self, elevator, aileron, rudder):
        super().__init__()
        self.commands = (elevator, aileron, rudder)

    def update(self, t_s, state, command):
        on = 1.0 if t_s >= 0.5 else 0.0
        return Surfaces(*(np.full(state.n_cases, on * c) for c in self.commands))


@pytest.mark.parametrize("amplitude_deg", [0.5, 20.0, 60.0])  # linear, rate-limited, position-limited
def test_jsbsim_actuators_are_the_held_command_discretisation_with_limits(amplitude_deg):
    a = amplitude_deg * RAD_PER_DEG
    point = point_by_name("cruise")
    result = simulate(JSBSimBackend(), _Steps(a, -a, a), scenario_by_name("trim-hold"), [point], 3.0)[0]
    d = result.data
    specs = actuator_specs()
    for surface, sign in (("elevator", 1), ("aileron", -1), ("rudder", 1)):
        actuator = DiscreteActuator(specs[surface], 0.01)
        limits = d["rudder_limit_rad"].to_numpy() if surface == "rudder" else np.full(len(d), specs[surface].position_limit_rad)
        expected = [0.0]
        for k in range(1, len(d)):
            command = sign * a if d["time_s"].iloc[k - 1] >= 0.5 else 0.0
            expected.append(actuator.step(command, limits[k]))
        assert np.allclose(d[f"{surface}_rad"], expected, rtol=1e-9, atol=1e-12), surface
    assert np.max(np.abs(d["elevator_rad"])) <= 35 * RAD_PER_DEG + 1e-12


def test_trim_holds_for_60_s_at_the_four_points():
    points = [point_by_name(n) for n in THESIS_POINTS]
    results = simulate(JSBSimBackend(), make_controller("none"), scenario_by_name("trim-hold"), points, 60.0)
    for point, result in zip(points, results):
        d = result.data
        ref = reference_condition(point)
        assert result.status == "ok"
        assert np.max(np.abs(d["u_fps"] - ref.u_fps)) < 1e-6
        assert np.max(np.abs(d["w_fps"] - ref.w_fps)) < 1e-6
        assert np.max(np.abs(d["theta_pert_rad"])) < 1e-9
        assert np.max(np.abs(d["q_rad_s"])) < 1e-10
        assert np.max(np.abs(d["altitude_ft"] - point.altitude_ft)) < 1e-3
        # JSBSim's speed of sound differs from ours by 2 parts in a million
        assert np.max(np.abs(d["mach"] - point.mach)) < 5e-6


@pytest.mark.slow
def test_crosscheck_passes_at_the_default_points():
    points = [point_by_name(n) for n in DEFAULT_POINTS]
    cases, _ = crosscheck(points, DEFAULT_SCENARIOS)
    assert len(cases) == 3 * len(points) == 15
    failures = [(c["point"], c["scenario"], name, round(v["pct_diff"], 3))
                for c in cases for name, v in c["signals"].items() if not v["pass"]]
    assert not failures
    # the doublets excite what they should, so the percentages mean something
    by_case = {(c["point"], c["scenario"]): c["signals"] for c in cases}
    for point in DEFAULT_POINTS:
        assert by_case[(point, "elevator-doublet")]["q_rad_s"]["excited"]
        assert by_case[(point, "aileron-doublet")]["p_rad_s"]["excited"]
        assert by_case[(point, "rudder-doublet")]["r_rad_s"]["excited"]
        for name in ("q_rad_s", "theta_rad"):
            assert by_case[(point, "elevator-doublet")][name]["pct_diff"] < 0.5


def test_closed_loop_tolerances_are_1_percent_on_the_motion_and_2_on_the_surfaces():
    from harness.jsbsim.crosscheck import CLOSED_LOOP_TOLERANCES

    assert all(CLOSED_LOOP_TOLERANCES[name].pct <= 1.0 for name in ("q_rad_s", "p_rad_s", "r_rad_s", "theta_rad", "phi_rad"))
    assert all(CLOSED_LOOP_TOLERANCES[name].pct <= 2.0 for name in ("elevator_rad", "aileron_rad", "rudder_rad"))


@pytest.mark.slow
@pytest.mark.parametrize("points", [DEFAULT_POINTS, ("0.6/12000", "0.82/33000", "FC6", "FC9")],
                         ids=["four-points", "points-in-no-list"])
def test_closed_loop_crosscheck_passes(points):
    from harness.assess.campaigns import points_of

    points = points_of(points)
    for controller, scenario in DEFAULT_CLOSED_LOOP:
        cases, _ = crosscheck(points, [scenario], controller)
        failures = [(c["point"], name, round(v["pct_diff"], 3))
                    for c in cases for name, v in c["signals"].items() if not v["pass"]]
        assert not failures, controller
        assert all(c["signals"]["q_rad_s" if scenario == "q-step" else "p_rad_s"]["excited"] for c in cases)


class _RollingPullUp(Controller):
    name = "rolling-pull-up"

    def update(self, t_s, state, command):
        on = 1.0 if 1.0 <= t_s < 4.0 else 0.0
        n = state.n_cases
        return Surfaces(np.full(n, -0.1 * on), np.full(n, 0.35 * on), np.full(n, 0.1 * on))


def test_ixz_sign_against_a_roll_yaw_coupled_response(tmp_path):
    """The file's -Ixz matches the native plant; the opposite sign matches it worse."""
    flipped = tmp_path / "root"
    shutil.copytree(aircraft_dir(), flipped / "aircraft" / "b747")
    path = flipped / "aircraft" / "b747" / AIRCRAFT_FILE
    text = path.read_text()
    assert '<ixz unit="SLUG*FT2">-970056.0</ixz>' in text
    path.write_text(text.replace('<ixz unit="SLUG*FT2">-970056.0</ixz>', '<ixz unit="SLUG*FT2">970056.0</ixz>'))
    point = [point_by_name("cruise")]
    scenario = scenario_by_name("trim-hold")
    native = simulate(NativeBackend(equations="full"), _RollingPullUp(), scenario, point, 10.0)[0]
    right = compare_results(native, simulate(JSBSimBackend(), _RollingPullUp(), scenario, point, 10.0)[0])
    wrong = compare_results(native, simulate(JSBSimBackend(aircraft_root_dir=flipped), _RollingPullUp(), scenario,
                                             point, 10.0)[0])
    assert right["pass"]
    # measured: phi 0.27 % against 1.37 %, p 0.37 against 0.67, r 0.64 against 1.03
    assert right["signals"]["phi_rad"]["pct_diff"] < 0.3 * wrong["signals"]["phi_rad"]["pct_diff"]
    for name in ("p_rad_s", "r_rad_s", "q_rad_s"):
        assert right["signals"][name]["pct_diff"] < 0.75 * wrong["signals"][name]["pct_diff"], name


@pytest.mark.parametrize("point_name", THESIS_POINTS)
def test_every_script_runs_and_matches_the_native_plant(point_name):
    case, native, scripted = check_script(script_path(point_name))
    assert case["pass"], {k: v["pct_diff"] for k, v in case["signals"].items() if not v["pass"]}
    assert scripted.data["time_s"].iloc[-1] == pytest.approx(40.0, abs=0.011)
    for name in ("q_rad_s", "p_rad_s", "r_rad_s"):
        assert case["signals"][name]["excited"]


@pytest.mark.parametrize("point_name", THESIS_POINTS)
def test_every_script_runs_with_the_jsbsim_command_line_program(tmp_path, point_name):
    program = Path(sys.executable).parent / "jsbsim"
    if not program.exists():
        pytest.skip("the jsbsim program is not installed beside this Python")
    done = subprocess.run([str(program), f"--root={aircraft_root()}", "--simulation-rate=100",
                           f"--outputpath={tmp_path}", "--nohighlight", str(script_path(point_name))],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:]
    (csv,) = tmp_path.glob("*.csv")
    lines = csv.read_text().splitlines()
    assert lines[0].startswith("Time,u_fps")
    assert len(lines) > 3900


def _broken_root(tmp_path, edit):
    root = tmp_path / "root"
    shutil.copytree(aircraft_dir(), root / "aircraft" / "b747")
    edit(root / "aircraft" / "b747")
    return root


@pytest.mark.parametrize("edit, message", [
    (lambda d: (d / AIRCRAFT_FILE).unlink(), "No JSBSim aircraft at"),
    (lambda d: (d / AIRCRAFT_FILE).write_text((d / AIRCRAFT_FILE).read_text().replace("</metrics>", "")),
     "is not well-formed XML"),
    (lambda d: (d / AIRCRAFT_FILE).write_text(
        (d / AIRCRAFT_FILE).read_text().replace("velocities/u-aero-fps</property>", "velocities/u-aero-fsp</property>")),
     "JSBSim refused the aircraft file .*: .*The property velocities/u-aero-fsp does not exist"),
    (lambda d: (d / FCS_FILE).write_text((d / FCS_FILE).read_text().replace("<c6>450.0</c6>", "")),
     r"JSBSim crashed \(signal \d+\) loading the aircraft file"),
])
def test_bad_aircraft_files_are_refused_without_crashing(tmp_path, edit, message):
    root = _broken_root(tmp_path, edit)
    with pytest.raises(HarnessError, match=message):
        JSBSimBackend(aircraft_root_dir=root)


def test_bad_aircraft_root_through_the_command_line(tmp_path):
    root = _broken_root(tmp_path, lambda d: (d / FCS_FILE).write_text((d / FCS_FILE).read_text().replace("<c6>450.0</c6>", "")))
    done = subprocess.run([sys.executable, "-m", "harness", "run", "--backend", "jsbsim", "--aircraft-root", str(root),
                           "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=300, cwd=REPO)
    assert done.returncode == 2
    assert done.stderr.startswith("b747-harness: error: JSBSim") and done.stderr.count("\n") == 1
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize("scenario", ["trim-hold", "elevator-doublet", "aileron-doublet", "rudder-doublet",
                                      "q-step", "q-pulse", "p-step", "r-step"])
def test_every_scenario_runs_on_jsbsim(scenario):
    result = simulate(JSBSimBackend(), make_controller("none"), scenario_by_name(scenario),
                      [point_by_name("descent")], 8.0)[0]
    assert result.status == "ok"
    assert result.metadata["backend"]["name"] == "jsbsim"


def test_batch_on_jsbsim_equals_single_runs():
    points = [point_by_name("climb"), point_by_name("approach")]
    scenario = scenario_by_name("rudder-doublet")
    batch = simulate(JSBSimBackend(), make_controller("none"), scenario, points, 5.0)
    for point, from_batch in zip(points, batch):
        single = simulate(JSBSimBackend(), make_controller("none"), scenario, [point], 5.0)[0]
        assert np.array_equal(from_batch.data.to_numpy(), single.data.to_numpy())


def test_the_backend_state_is_jsbsims_next_frame():
    """The State after a step is what JSBSim's next integration gives (it does not depend on the next
    command): rates exactly, velocities and air data to rounding, Euler angles within 1e-6 rad."""
    from harness.jsbsim.backend import JSBSimBackend
    from harness.state import STATE_INDEX

    backend = JSBSimBackend()
    state = backend.reset([point_by_name("cruise")])
    fdm = backend._fdms[0]
    raw = {"p_rad_s": "velocities/p-rad_sec", "r_rad_s": "velocities/r-rad_sec", "u_fps": "velocities/u-fps",
           "v_fps": "velocities/v-fps", "w_fps": "velocities/w-fps", "phi_rad": "attitude/phi-rad",
           "theta_rad": "attitude/theta-rad", "altitude_ft": "position/h-sl-ft", "alpha_rad": "aero/alpha-rad",
           "beta_rad": "aero/beta-rad"}
    tolerance = {"p_rad_s": 1e-15, "r_rad_s": 1e-15, "phi_rad": 1e-6, "theta_rad": 1e-6}
    predicted = None
    for k in range(400):
        t = k * backend.dt_s
        elevator = 0.02 if 1.0 <= t < 2.0 else 0.0
        aileron = 0.03 if 2.0 <= t < 3.0 else 0.0
        state = backend.step(Surfaces(np.array([elevator]), np.array([aileron]), np.zeros(1)))
        if predicted is not None:
            for name, prop in raw.items():
                assert abs(fdm[prop] - predicted[name]) <= tolerance.get(name, 1e-6 * max(1.0, abs(fdm[prop]))), name
        predicted = {name: state.values[STATE_INDEX[name], 0] for name in raw}


def test_the_script_command_writes_its_csv_and_one_replay_figure(tmp_path, capsys):
    from harness.cli import main

    code = main(["script", str(script_path("cruise")), "--out", str(tmp_path)])
    assert code == 0, capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b747_cruise_doublets.csv", "b747_cruise_doublets_replay.png"]
