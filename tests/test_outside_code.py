"""Outside code never runs in the harness's own process: one test a class of fault (docs/plugins.md's threat
model: outside code is faulty, not malicious). Each runs the command as a user does, in a fresh interpreter."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MARKER_S = "613.25"  # a sleep no other process on the machine runs: what a plug-in leaves behind is found by it
PLUG_IN = f'''
import os, subprocess, sys, time
import numpy as np
from controllers.base import Controller
from harness.state import Surfaces

HOW = os.environ.get("HOW", "")
if HOW == "import-exit":
    os._exit(0)
if HOW == "import-sysexit":
    sys.exit(0)


class Bad(Controller):
    name = "bad"

    def __init__(self, **params):
        super().__init__(**params)
        if HOW == "init-block":
            time.sleep(1000)

    def update(self, t_s, state, command):
        if HOW == "print":
            print("x" * 10000)
            print("y" * 1000, file=sys.stderr)
        if HOW == "update-exit":
            os._exit(0)
        if HOW == "leak" and t_s == 0.0:
            subprocess.Popen(["sleep", "{MARKER_S}"], start_new_session=True)
            if os.fork() == 0:
                time.sleep(600)
        z = np.zeros(state.n_cases)
        return Surfaces(-0.5 * (command.q_cmd_rad_s - state.q_rad_s), z, z)


class NaNLaw(Bad):
    def update(self, t_s, state, command):
        z = np.zeros(state.n_cases)
        return Surfaces(z + np.nan, z, z)


class BadLoop(Bad):
    def loop_transfer(self, point, channel):
        return "not a transfer function"
'''


def _harness(tmp_path, how, *arguments, timeout=300):
    (tmp_path / "bad.py").write_text(PLUG_IN)
    env = {**os.environ, "PYTHONPATH": str(REPO), "HOW": how}
    return subprocess.run([sys.executable, "-m", "harness", *arguments], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=timeout)


def _left_behind() -> list[str]:
    done = subprocess.run(["pgrep", "-f", f"sleep {MARKER_S}"], capture_output=True, text=True)
    return done.stdout.split()


@pytest.mark.parametrize("how", ["import-exit", "import-sysexit"])
@pytest.mark.parametrize("command", [["run", "--scenario", "q-step", "--duration-s", "2", "--out", "out"],
                                     ["margins", "--out", "out"], ["tune", "--param", "K=0.1:1", "--budget", "10"],
                                     ["crosscheck", "--point", "cruise", "--scenario", "q-step", "--out", "out"],
                                     ["clear", "--budget", "80", "--out", "out"]],
                         ids=["run", "margins", "tune", "crosscheck", "clear"])
def test_a_plug_in_that_ends_its_process_at_import_ends_the_command_in_one_sentence(tmp_path, command, how):
    done = _harness(tmp_path, how, command[0], "--controller", "bad.py:Bad", *command[1:])
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1 and "the outside controller 'bad.py:Bad' ended the" in done.stderr
    assert done.stdout == ""


@pytest.mark.parametrize("command", [["assess", "--out", "out"], ["sweep", "spec.toml", "--out", "out"]],
                         ids=["assess", "sweep"])
def test_a_plug_in_that_fails_to_load_is_refused_before_any_work_by_assess_and_sweep(tmp_path, command):
    (tmp_path / "spec.toml").write_text('[sweep]\nname = "s"\nscenarios = ["q-step"]\nduration_s = 2.0\n'
                                        '[[controllers]]\nname = "bad.py:Bad"\n[points]\nnames = ["cruise"]\n')
    arguments = [*command[:1], "--controller", "bad.py:Bad", *command[1:]] if command[0] == "assess" else command
    done = _harness(tmp_path, "import-exit", *arguments)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert "Plug-in 'bad.py:Bad' failed to load: its process exited with status 0" in done.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_plug_in_blocking_in_its_constructor_is_stopped_at_the_time_limit(tmp_path):
    start = time.monotonic()
    done = _harness(tmp_path, "init-block", "margins", "--controller", "bad.py:Bad", "--time-limit-s", "2",
                    "--out", "out", timeout=120)
    assert done.returncode == 1 and "ran past its wall-time limit" in done.stderr and "Traceback" not in done.stderr
    assert time.monotonic() - start < 60


def test_what_a_plug_in_prints_goes_to_a_log_beside_the_outputs_not_into_the_output(tmp_path):
    done = _harness(tmp_path, "print", "run", "--controller", "bad.py:Bad", "--scenario", "q-step", "--duration-s",
                    "2", "--out", "out", "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["status"] == "ok" and done.stderr == ""
    log = (tmp_path / "out" / "outside-code.log").read_text()
    assert "x" * 10000 in log and "y" * 1000 in log


@pytest.mark.parametrize("command", [["run", "--scenario", "q-step", "--duration-s", "2", "--out", "out"],
                                     pytest.param(["margins", "--out", "out", "--time-limit-s", "30"],
                                                  marks=pytest.mark.slow)], ids=["run", "margins"])
def test_nothing_a_plug_in_starts_outlives_the_command(tmp_path, command):
    assert _left_behind() == []
    done = _harness(tmp_path, "leak", command[0], "--controller", "bad.py:Bad", *command[1:])
    assert "Traceback" not in done.stderr, done.stderr
    assert _left_behind() == []


@pytest.mark.jsbsim
def test_a_cross_check_case_whose_runs_stop_is_recorded_failed_not_a_traceback(tmp_path):
    done = _harness(tmp_path, "", "crosscheck", "--controller", "bad.py:NaNLaw", "--point", "cruise", "--scenario",
                    "q-step", "--out", "out", "--json")
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    (case,) = json.loads(done.stdout)["cases"]
    assert case["pass"] is False and case["signals"] == {} and "non-finite" in case["stopped"]["native"]
    assert "nonfinite-command" in (tmp_path / "out" / "crosscheck.csv").read_text()


@pytest.mark.slow
def test_a_loop_transfer_python_control_cannot_take_is_said_beside_the_nonlinear_margins(tmp_path):
    done = _harness(tmp_path, "", "margins", "--controller", "bad.py:BadLoop", "--out", "out", "--json")
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    report = json.loads(done.stdout)
    assert "linear" not in report and "gave no loop python-control can take" in report["linear_error"]
    assert report["gain_margin_db"]["upper"] > 0
