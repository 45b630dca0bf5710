"""Run a JSBSim script (scripts/*.xml) and replay its logged surface commands on the native plant.

The script's CSV must log the columns of harness.jsbsim.properties.SCRIPT_OUTPUTS (its own scripts do).
The native plant starts at the trim of the script's initial Mach and altitude (read from the first
CSV row) and is driven by the script's surface commands; the two are compared as in the cross-check.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from harness.state import Surfaces
from harness.jsbsim.xml_safety import check_script_use, read_xml
from harness import progress
from harness.errors import HarnessError
from harness.flight_points import FlightPoint
from harness.jsbsim.properties import SCRIPT_OUTPUTS
from harness.results import Result
from harness.runner import MAX_DURATION_S


class ReplayController:
    """Surface commands read from a recorded history, sample by sample (no feedback); a controller in the
    runner's sense (harness.state.ControllerLike)."""

    name = "replay"
    description = "surface commands replayed from a recorded history"

    def __init__(self, time_s: np.ndarray, commands: Surfaces):
        self.params: dict = {}
        self._time_s = np.asarray(time_s)
        self._commands = commands

    def reset(self, state, dt_s: float) -> None:
        pass

    def signals(self) -> dict:
        return {}

    def update(self, t_s, state, command) -> Surfaces:
        k = min(int(np.searchsorted(self._time_s, t_s - 1e-9)), len(self._time_s) - 1)
        ones = np.ones(state.n_cases)
        return Surfaces(*(ones * c[k] for c in self._commands))


MAX_SCRIPT_DT_S = 0.1


def validate_script(script: Path, out_dir: Path, root: Path | None = None) -> None:
    """Refuse, before JSBSim sees it, a script that is not well-formed XML, declares an entity, gives a nan or an
    infinity, asks for a step that is not in (0, 0.1] s (or sets simulation/dt anywhere else), a run longer than an
    hour, or names an output outside ``out_dir``; with ``root``, also one that does not ``<use>`` the root's aircraft
    from an initialisation file inside it (harness.jsbsim.xml_safety.check_script_use)."""
    tree = read_xml(script, "script")
    for run in tree.iter("run"):
        try:
            start, end, dt = (float(run.get(name, default)) for name, default in
                              (("start", "0"), ("end", "nan"), ("dt", "nan")))
        except ValueError:
            raise HarnessError(f"The script {script} gives a <run> start, end or dt that is not a number.") from None
        if not 0.0 < dt <= MAX_SCRIPT_DT_S:
            raise HarnessError(f"The script {script} asks for dt = {dt:g} s; accepted: above 0 and at most "
                               f"{MAX_SCRIPT_DT_S:g} s.")
        if not 0.0 < end - start <= MAX_DURATION_S:
            raise HarnessError(f"The script {script} runs from {start:g} to {end:g} s; accepted: a run of more than 0 "
                               f"and at most {MAX_DURATION_S:g} s.")
    for element in tree.iter():  # an event or a property setting the step would bypass the check above
        if "simulation/dt" in (element.get("name", ""), (element.text or "").strip()) and element.tag != "run":
            raise HarnessError(f"The script {script} sets simulation/dt in a <{element.tag}>; the step is the "
                               "<run>'s dt alone.")
    folder = out_dir.resolve()
    for output in tree.iter("output"):
        name = output.get("name", "")
        if name and folder not in (folder / name).resolve().parents:
            raise HarnessError(f"The script {script} writes its output to '{name}', outside the output folder; give a "
                               "plain file name.")
    if root is not None:
        check_script_use(script, tree, root)


def run_jsbsim_script(script: Path, root: Path, out_dir: Path) -> pd.DataFrame:
    """Run the script in JSBSim in a child process (after the aircraft passed its own child-process check and
    the script passed validate_script); its CSV output."""
    from harness.containment import run_contained
    from harness.jsbsim.backend import validate_aircraft_root

    script = Path(script).resolve()
    if not script.is_file():
        raise HarnessError(f"The script {script} is not a regular file; give a JSBSim script file." if script.exists()
                           else f"No script file {script}.")
    root = validate_aircraft_root(root)
    validate_script(script, out_dir, root)
    out_dir.mkdir(parents=True, exist_ok=True)
    outcome = run_contained(_run_in_jsbsim, (script, root, out_dir), time_limit_s=MAX_DURATION_S)
    if outcome.failure is not None:
        reason = outcome.failure.split(": ", 1)[-1] if outcome.failure.startswith("HarnessError") else outcome.failure
        raise HarnessError(reason if outcome.failure.startswith("HarnessError") else
                           f"JSBSim failed running {script}: {reason}.")
    outputs = sorted(out_dir.glob("*.csv"))
    if not outputs:
        raise HarnessError(f"The script {script} wrote no CSV output.")
    frame = pd.read_csv(outputs[0])
    missing = [caption for caption, _ in SCRIPT_OUTPUTS if caption not in frame.columns]
    if missing:
        raise HarnessError(f"The script's CSV output {outputs[0]} lacks the column '{missing[0]}'.")
    return frame


def _run_in_jsbsim(script: Path, root: Path, out_dir: Path) -> None:
    from harness.jsbsim.backend import _quiet_jsbsim, said

    jsbsim = _quiet_jsbsim()
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_output_path(str(out_dir))
    try:
        if not fdm.load_script(str(script)):
            raise HarnessError(f"JSBSim could not load the script {script}: {said() or 'it gave no reason'}")
        fdm.run_ic()
        while fdm.run():
            pass
    except jsbsim.BaseError as exc:
        raise HarnessError(f"JSBSim failed running {script}: {exc}") from None
    finally:
        del fdm  # closes the output file


def script_result(frame: pd.DataFrame, script: Path) -> Result:
    """The script's log as a Result with State field names (q relative to level flight)."""
    data = pd.DataFrame({"time_s": frame["Time"].to_numpy()})
    for caption, _ in SCRIPT_OUTPUTS:
        data[caption] = frame[caption].to_numpy()
    data["q_rad_s"] = data["q_aero_rad_s"] - data["q0_rad_s"]
    psi = data["psi_rad"].to_numpy()
    data["psi_rad"] = np.where(psi > np.pi, psi - 2 * np.pi, psi)
    meta = {"script": str(script), "backend": {"name": "jsbsim-script"}}
    return Result(data=data, metadata=meta)


def check_script(script: Path, root: Path | None = None, out_dir: Path | None = None) -> tuple[dict, Result, Result]:
    """Run the script, replay it on the native plant, compare: (case, native result, script result)."""
    from harness.plant.aircraft_data import aircraft_root
    from harness.jsbsim.crosscheck import compare_results
    from harness.backend import make_backend
    from harness.runner import simulate
    from harness.scenarios import scenario_by_name

    root = Path(root) if root else aircraft_root()
    with tempfile.TemporaryDirectory() as scratch:
        frame = run_jsbsim_script(script, root, Path(out_dir or scratch) / "jsbsim")
        progress.advance(1.0, "the native plant replaying the script's inputs")
    scripted = script_result(frame, script)
    d = scripted.data
    dt = float(d["time_s"].iloc[1] - d["time_s"].iloc[0])
    point = FlightPoint(float(d["mach"].iloc[0]), float(d["altitude_ft"].iloc[0]), Path(script).stem)
    # row k of the log holds the command that drove frame k + 1 (JSBSim logs before it steps)
    commands = Surfaces(*(d[f"{s}_cmd_rad"].to_numpy()[1:] for s in ("elevator", "aileron", "rudder")))
    replay = ReplayController(d["time_s"].to_numpy()[:-1], commands)
    duration_s = float(round(d["time_s"].iloc[-1], 9))
    native = simulate(make_backend("native", dt_s=dt), replay, scenario_by_name("trim-hold"), [point],
                      duration_s)[0]
    case = {"point": point.label, "scenario": Path(script).name, "controller": "replay",
            **compare_results(native, scripted, jsbsim_lags=True)}
    return case, native, scripted
