"""Faulty plug-ins, the second round (docs/plugins.md's threat model): a log that would fill the disk, children that
outlive a killed harness, a plug-in that changes the working directory, complex commands, a process that ends
itself, old star imports, idle limits. Each fault once as a user meets it (a fresh interpreter) where that is the
point, else in this process."""

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harness import containment
from harness.errors import HarnessError

REPO = Path(__file__).resolve().parents[1]
PLUG_IN = '''
import os, signal, subprocess, sys, time
import numpy as np
from controllers.base import Controller, Parameter
from harness.state import Surfaces

HOW = os.environ.get("HOW", "")
PIDS = os.environ.get("PIDS", "")


class Faulty(Controller):
    name = "faulty"
    parameters = {"K": Parameter(0.5, "gain", positive=True)}

    def __init__(self, **params):
        super().__init__(**params)
        if HOW == "chdir":
            os.chdir("/")

    def update(self, t_s, state, command):
        z = np.zeros(state.n_cases)
        if HOW == "print":
            sys.stdout.write("x" * 199_999 + "\\n")
        if HOW == "chdir":
            os.chdir("/")
        if HOW == "complex":
            return Surfaces(z + 0.01j, z, z)
        if HOW == "leak" and t_s == 0.0:
            with open(PIDS, "a") as pids:
                pids.write(f"{subprocess.Popen(['sleep', '611.37'], start_new_session=True).pid}\\n")
                if (pid := os.fork()) == 0:
                    os.execvp("sleep", ["sleep", "611.38"])
                pids.write(f"{pid}\\n")
            if os.fork() == 0:  # a daemon: double fork, a session of its own, never an exec
                os.setsid()
                if os.fork() == 0:
                    with open(PIDS, "a") as pids:
                        pids.write(f"{os.getpid()}\\n")
                    time.sleep(600)
                os._exit(0)
        if (HOW == "leak" and t_s > 0.1) or (HOW == "hang" and t_s >= 0.5):
            time.sleep(600)
        if t_s >= 0.2:
            if HOW == "os-exit":
                os._exit(4)
            if HOW == "segv":
                os.kill(os.getpid(), signal.SIGSEGV)
            if HOW == "sigterm":
                os.kill(os.getpid(), signal.SIGTERM)
        return Surfaces(-self.params["K"] * (command.q_cmd_rad_s - state.q_rad_s), z, z)
'''
OLD_STYLE = '''from harness.actuators import *
from controllers.base import Controller


class Old(Controller):
    name = "old"

    def update(self, t_s, state, command):
        return Surfaces(0.0, 0.0, 0.0)
'''


def _harness(tmp_path, how, *arguments, timeout=300, **extra_env):
    (tmp_path / "faulty.py").write_text(PLUG_IN)
    env = {**os.environ, "PYTHONPATH": str(REPO), "HOW": how, **extra_env}
    return subprocess.run([sys.executable, "-m", "harness", *arguments], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=timeout)


def _one_sentence(done, code: int) -> str:
    assert done.returncode == code and "Traceback" not in done.stderr, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, done.stderr
    return lines[0]


@pytest.fixture
def plug_in(tmp_path, monkeypatch):
    """The plug-in loaded in this process, misbehaving as asked."""
    from controllers import make_controller

    (tmp_path / "faulty.py").write_text(PLUG_IN)

    def load(how: str):
        monkeypatch.setenv("HOW", how)
        return make_controller(f"{tmp_path / 'faulty.py'}:Faulty")

    return load


# -- 1. outside code's log is capped, head and tail kept, the cut said ------------------------------------

def _print_bytes(n_lines: int, tag: str) -> str:
    for i in range(n_lines):
        print(f"{tag} line {i:06d} " + "é" * 40)  # multi-byte characters: a cut never splits one
    return "done"


def _marker_count(text: str) -> int:
    (count,) = re.findall(r"\[b747-harness: (\d+) bytes of outside code's output cut here", text)
    return int(count)


def test_the_log_keeps_its_head_and_tail_and_says_how_many_bytes_it_cut(tmp_path, monkeypatch):
    monkeypatch.setattr(containment, "LOG_HEAD_BYTES", 50_000)
    monkeypatch.setattr(containment, "LOG_TAIL_BYTES", 50_000)
    log = tmp_path / "outside-code.log"
    outcome = containment.run_contained(_print_bytes, (20_000, "a"), log_path=log)
    assert outcome.value == "done"
    text = log.read_text(encoding="utf-8")  # whole characters only
    line = "a line 000000 " + "é" * 40 + "\n"
    total = 20_000 * len(line.encode())
    assert text.startswith(line) and text.endswith(line.replace("000000", "019999"))
    assert log.stat().st_size <= 50_000 + 2 * 50_000 + 256 < total
    marker = re.search(r"\n\[b747-harness: .*\]\n", text)[0]
    assert _marker_count(text) == total - (log.stat().st_size - len(marker.encode()))


def test_two_processes_writing_one_log_share_its_cap(tmp_path, monkeypatch):
    monkeypatch.setattr(containment, "LOG_HEAD_BYTES", 40_000)
    monkeypatch.setattr(containment, "LOG_TAIL_BYTES", 40_000)
    log = tmp_path / "outside-code.log"
    children = [containment.Child(_print_bytes, (10_000, tag), log_path=log) for tag in "ab"]
    try:
        while not all(child.poll() for child in children):
            containment.wait_any(children)
    finally:
        for child in children:
            child.kill()
    text = log.read_text(encoding="utf-8")
    assert len(re.findall(r"\[b747-harness: \d+ bytes", text)) == 1
    size = log.stat().st_size
    marker = re.search(r"\n\[b747-harness: .*\]\n", text)[0]
    assert _marker_count(text) == 2 * 10_000 * len(("a line 000000 " + "é" * 40 + "\n").encode()) - (size - len(marker))


def test_a_plug_in_that_prints_much_leaves_a_capped_log(tmp_path):
    done = _harness(tmp_path, "print", "run", "--controller", "faulty.py:Faulty", "--scenario", "q-step",
                    "--duration-s", "1", "--out", "out", "--no-plot")
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    log = tmp_path / "out" / "outside-code.log"
    printed = 101 * 200_000  # a line a step, 1 s at 0.01 s and the last sample's
    assert log.stat().st_size <= containment.LOG_HEAD_BYTES + 2 * containment.LOG_TAIL_BYTES + 256 < printed
    assert _marker_count(log.read_text()) > 0


# -- 2. nothing outside code starts outlives a harness killed outright ---------------------------------

def _alive(pid: int, start: str) -> bool:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
    except OSError:
        return False
    return fields[0] != "Z" and fields[19] == start


def _leaked(pids_file: Path, deadline_s: float = 120.0) -> dict[int, str]:
    """The three processes the plug-in leaks (a new session's program, a fork's exec, a daemon), by pid with their
    start times, once all exist."""
    deadline = time.monotonic() + deadline_s
    while time.monotonic() < deadline:
        pids = [int(p) for p in pids_file.read_text().split()] if pids_file.exists() else []
        if len(pids) == 3:
            starts = {pid: Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[19] for pid in pids}
            return starts
        time.sleep(0.1)
    raise AssertionError("the plug-in did not leak its three processes")


def _wait_gone(leaked: dict[int, str], within_s: float = 30.0) -> list[int]:
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline and any(_alive(pid, start) for pid, start in leaked.items()):
        time.sleep(0.1)
    return [pid for pid, start in leaked.items() if _alive(pid, start)]


def _watchdog_of(harness: int) -> int:
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        if "(b747-watchdog)" in text and int(text.rpartition(")")[2].split()[1]) == harness:
            return int(stat.parent.name)
    raise AssertionError("no watchdog")


def _leaking_harness(tmp_path) -> tuple[subprocess.Popen, dict[int, str]]:
    (tmp_path / "faulty.py").write_text(PLUG_IN)
    pids = tmp_path / "pids"
    env = {**os.environ, "PYTHONPATH": str(REPO), "HOW": "leak", "PIDS": str(pids)}
    harness = subprocess.Popen([sys.executable, "-m", "harness", "run", "--controller", "faulty.py:Faulty",
                                "--scenario", "q-step", "--duration-s", "5", "--out", "out", "--no-plot"],
                               cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        return harness, _leaked(pids)
    except BaseException:
        harness.kill()
        harness.wait()
        raise


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="Linux's /proc")
def test_what_a_plug_in_starts_dies_with_a_harness_killed_outright(tmp_path):
    harness, leaked = _leaking_harness(tmp_path)
    harness.send_signal(signal.SIGKILL)
    harness.wait()
    assert _wait_gone(leaked) == []


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="Linux's /proc")
def test_the_next_command_ends_what_a_harness_killed_with_its_watchdog_left(tmp_path):
    harness, leaked = _leaking_harness(tmp_path)
    os.kill(_watchdog_of(harness.pid), signal.SIGKILL)
    harness.send_signal(signal.SIGKILL)
    harness.wait()
    time.sleep(0.5)
    assert all(_alive(pid, start) for pid, start in leaked.items())  # nobody left to end them
    done = _harness(tmp_path, "", "run", "--controller", "faulty.py:Faulty", "--scenario", "q-step", "--duration-s",
                    "0.1", "--out", "out2", "--no-plot")
    assert done.returncode == 0, done.stderr
    assert _wait_gone(leaked, within_s=5.0) == []


# -- 3. a plug-in that changes the working directory moves no path ---------------------------------------

@pytest.mark.parametrize("command", [
    ["run", "--scenario", "q-step", "--duration-s", "2", "--out", "out", "--params", "params.toml", "--no-plot"],
    ["margins", "--out", "out", "--params", "params.toml"],
    pytest.param(["tune", "--param", "K=0.1:1", "--budget", "10", "--points", "cruise", "--out", "out"],
                 marks=pytest.mark.slow),
    pytest.param(["clear", "--budget", "80", "--out", "out"], marks=pytest.mark.slow),
], ids=["run", "margins", "tune", "clear"])
def test_a_plug_in_that_changes_directory_moves_no_path_of_the_command(tmp_path, command):
    (tmp_path / "params.toml").write_text("[params]\nK = 0.6\n")
    done = _harness(tmp_path, "chdir", command[0], "--controller", "faulty.py:Faulty", *command[1:])
    assert done.returncode in (0, 1) and "Traceback" not in done.stderr, done.stderr  # 1: tune's, clear's verdicts
    assert "no file" not in done.stderr and "map-like callable" not in done.stderr and done.stdout
    if command[0] != "margins":  # margins writes files only for a law with a loop_transfer
        assert [p.name for p in (tmp_path / "out").iterdir() if p.name != "outside-code.log"]


def test_a_relative_plug_in_is_found_from_where_the_command_started(tmp_path, monkeypatch):
    from controllers import loading

    (tmp_path / "faulty.py").write_text(PLUG_IN)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(loading, "_ORIGIN", [])
    loading.find_files_from(".")
    monkeypatch.chdir("/")
    assert loading.resolve_controller("faulty.py:Faulty").name == "faulty"


# -- 4. a complex command is the plug-in's fault, never silently made real --------------------------------

def test_a_complex_command_stops_the_case_naming_the_plug_in_and_the_value(plug_in):
    from harness import point_by_name, scenario_by_name, simulate
    from harness.plant.native import NativeBackend

    (result,) = simulate(NativeBackend(), plug_in("complex"), scenario_by_name("q-step"), [point_by_name("cruise")],
                         duration_s=1.0)
    assert result.status == "controller-error"
    reason = result.stop["reason"]
    assert "faulty.py:Faulty' returned a complex elevator command (0.01j at t = 0 s)" in reason, reason
    assert "NonRealCommand" in reason


def test_a_real_command_of_the_checked_plug_in_flies_as_before(plug_in):
    from harness import point_by_name, scenario_by_name, simulate
    from harness.plant.native import NativeBackend

    controller = plug_in("")
    assert type(controller).__name__ == "Faulty" and controller.name == "faulty"
    (result,) = simulate(NativeBackend(), controller, scenario_by_name("q-step"), [point_by_name("cruise")],
                         duration_s=1.0)
    assert result.status == "ok"


# -- 5. a plug-in that ends its process: exit 1, one sentence; the assessment says when -------------------

@pytest.mark.parametrize(("how", "said"), [("os-exit", "exited with status 4"), ("segv", "signal SIGSEGV"),
                                           ("sigterm", "signal SIGTERM")])
def test_a_plug_in_that_ends_its_process_ends_run_with_status_1(tmp_path, how, said):
    done = _harness(tmp_path, how, "run", "--controller", "faulty.py:Faulty", "--scenario", "q-step", "--duration-s",
                    "1", "--out", "out", "--no-plot")
    assert said in _one_sentence(done, 1)


@pytest.mark.parametrize("command", [["margins", "--out", "out"],
                                     ["tune", "--param", "K=0.1:1", "--budget", "10", "--points", "cruise"]],
                         ids=["margins", "tune"])
def test_a_plug_in_that_ends_its_process_ends_margins_and_tune_with_status_1(tmp_path, command):
    done = _harness(tmp_path, "os-exit", command[0], "--controller", "faulty.py:Faulty", *command[1:])
    assert "exited with status 4" in _one_sentence(done, 1)


def test_an_assessment_says_when_in_the_flight_the_plug_in_s_process_ended(tmp_path, monkeypatch):
    from harness.assess.campaigns import _s, backend_factory
    from harness.assess.outside import run_outside_series

    (tmp_path / "faulty.py").write_text(PLUG_IN)
    monkeypatch.setenv("HOW", "os-exit")
    series = _s("faulty", f"{tmp_path / 'faulty.py'}:Faulty", "q-step", ("cruise",))
    (result,) = run_outside_series(series, backend_factory("native")(False, 0), 0)
    assert result.status == "controller-error"
    assert math.isclose(result.stop["time_s"], 0.2, abs_tol=0.011)
    assert "exited with status 4 in its update at 0.20 s" in result.stop["reason"]


# -- 6. old import paths: star imports work, the move is said once -------------------------------------

def test_an_old_star_import_takes_the_moved_names_and_says_the_move_once(tmp_path):
    code = ("import warnings\nimport harness\nfrom harness.actuators import *\nfrom harness.actuators import Surfaces\n"
            "print(Surfaces.__module__, actuator_specs.__module__)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert done.stdout.split() == ["harness.state", "harness.plant.actuators"], done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("b747-harness: warning:")]
    assert lines == ["b747-harness: warning: harness.actuators has moved to harness.plant.actuators and harness.state; "
                     "the old path still works, deprecated: import from the new one."]


def test_the_moved_name_still_warns_under_w_error(tmp_path):
    code = "import harness\nfrom harness.native import NativeBackend\n"
    done = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", code], capture_output=True,
                          text=True, timeout=60, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert done.returncode == 1 and "DeprecationWarning: harness.native.NativeBackend has moved" in done.stderr


def test_a_plug_in_written_with_a_star_import_runs_and_the_command_says_the_move(tmp_path):
    (tmp_path / "old.py").write_text(OLD_STYLE)
    done = _harness(tmp_path, "", "run", "--controller", "old.py:Old", "--scenario", "q-step", "--duration-s", "1",
                    "--out", "out", "--no-plot", "--json")
    assert done.returncode == 0 and '"status": "ok"' in done.stdout, done.stderr
    assert done.stderr.count("b747-harness: warning: harness.actuators has moved to harness.plant.actuators") == 1


# -- 7. limits: refused unless finite and above 0; an idle limit that long cases do not trip -------------

@pytest.mark.parametrize("limit", [math.nan, math.inf, -1.0, 0.0, "60", True])
def test_containment_refuses_a_limit_that_is_not_a_positive_finite_number(limit):
    from controllers.loading import declare

    with pytest.raises(HarnessError, match="finite number of seconds above 0"):
        containment.run_contained(int, time_limit_s=limit)
    with pytest.raises(HarnessError, match="finite number of seconds above 0"):
        containment.Child(int, idle_limit_s=limit)
    with pytest.raises(HarnessError, match="finite number of seconds above 0"):
        declare("do-smc-p", time_limit_s=limit)


def test_the_idle_limit_of_margins_tune_crosscheck_and_clear_defaults_to_a_minute():
    from harness.cli import build_parser

    assert containment.IDLE_LIMIT_S == 60.0
    for argv in (["margins", "--controller", "x.py:X"], ["tune", "--controller", "x.py:X", "--param", "K=1:2"],
                 ["crosscheck"], ["clear", "--controller", "x.py:X"]):
        assert build_parser().parse_args(argv).time_limit_s == containment.IDLE_LIMIT_S, argv
    assert build_parser().parse_args(["run"]).time_limit_s == 600.0


def _long_case(seconds: float, ticking: bool) -> str:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        time.sleep(0.05)
        if ticking:
            containment.tick()
    return "done"


def _nested_beats(seconds: float) -> str:
    def beating():
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            time.sleep(0.2)
            containment.beat()
        return "done"

    return containment.run_contained(beating).value


def test_a_long_case_whose_updates_return_is_not_taken_for_a_hung_one():
    assert containment.run_contained(_long_case, (6.0, True), idle_limit_s=2.5).value == "done"
    outcome = containment.run_contained(_long_case, (60.0, False), idle_limit_s=2.5)
    assert outcome.timed_out


def test_the_cases_of_a_nested_child_restart_the_idle_limit_of_the_watched_one():
    assert containment.run_contained(_nested_beats, (6.0,), idle_limit_s=2.5, daemon=False).value == "done"


def test_a_plug_in_hung_in_update_under_margins_is_stopped_within_a_generous_bound(tmp_path):
    start = time.monotonic()
    done = _harness(tmp_path, "hang", "margins", "--controller", "faulty.py:Faulty", "--time-limit-s", "2", "--out",
                    "out")
    assert "ran past its wall-time limit" in _one_sentence(done, 1)
    assert time.monotonic() - start < 150  # the default limit was 300 s; this one is 2 s and 5 s of grace


@pytest.mark.slow
def test_a_plug_in_hung_in_update_under_assess_stops_its_cases_after_the_time_limit(tmp_path):
    """assess --time-limit-s: an outside series that goes that long without a case or an update is stopped, its
    cases controller-error saying when in the flight, and the assessment goes on (it used to wait 4 x 300 s)."""
    import pandas as pd

    start = time.monotonic()
    done = _harness(tmp_path, "hang", "assess", "--controller", "faulty.py:Faulty", "--no-margins", "--quiet",
                    "--time-limit-s", "3", "--out", "report")
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    assert time.monotonic() - start < 240
    metrics = pd.read_csv(tmp_path / "report" / "metrics.csv")
    outside = metrics[metrics["controller"].str.contains("faulty", na=False)]
    assert len(outside) == 4 and set(outside["status"]) == {"controller-error"}
