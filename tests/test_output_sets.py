"""A command's files are one set (harness.outputs.output_set): a failed, interrupted or killed command leaves the
earlier set whole and no orphan; files and folders follow the umask."""

import errno
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from harness import outputs
from harness.cli import main
from harness.errors import HarnessError
from harness.outputs import finish_killed_folder, finish_killed_sets, output_set, staged_folder, whole

REPO = Path(__file__).resolve().parents[1]

# each command small and quick, with the files it writes
COMMANDS = {
    "run": ["run", "--duration-s", "2"],
    "linear": ["linear", "--point", "cruise"],
    "margins": ["margins", "--controller", "pitch-rate-feedback", "--point", "FC8"],
    "tune": ["tune", "--controller", "ndi-pi", "--param", "Kp=2:6", "--budget", "10", "--points", "cruise"],
    "clear": ["clear", "--controller", "ndi-pi", "--criteria", "overshoot_ss_pct", "--budget", "14"],
    "crosscheck": ["crosscheck", "--point", "cruise", "--controller", "ndi-pi", "--scenario", "elevator-doublet"],
    "script": ["script", "scripts/b747_cruise_doublets.xml"],
    "assess": ["assess", "--campaign", "smc-p-term", "--quiet"],
}
QUICK = ("linear",)  # the rest (and SIGTERM but on linear) in the slow tier


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _earlier_set(tmp_path, command: str) -> tuple[Path, dict]:
    """The command's set written once, each file marked as the earlier set's; the folder and its snapshot."""
    out = tmp_path / "out"
    assert main([*COMMANDS[command], "--out", str(out)]) in (0, 1)
    for path in out.rglob("*"):
        if path.is_file():
            path.write_bytes(path.read_bytes() + b"\nearlier set\n")
    snapshot = _snapshot(out)
    assert snapshot, f"{command} wrote nothing to guard"
    return out, snapshot


def _fault_at_second_file(monkeypatch, fault: BaseException) -> None:
    """The second file a writer finishes (harness.outputs.whole) meets ``fault`` instead of its rename."""
    real, calls = outputs.follow_umask, []

    def faulty(path):
        calls.append(path)
        if len(calls) == 2:
            raise fault
        real(path)

    monkeypatch.setattr(outputs, "follow_umask", faulty)


def _command_ids(commands):
    return [pytest.param(c, marks=() if c in QUICK else pytest.mark.slow) for c in commands]


@pytest.mark.parametrize("command", _command_ids(QUICK))
def test_an_interrupt_in_the_write_phase_leaves_the_earlier_set_whole(tmp_path, monkeypatch, capsys, command):
    out, earlier = _earlier_set(tmp_path, command)
    _fault_at_second_file(monkeypatch, KeyboardInterrupt())  # what SIGTERM and Ctrl-C raise (harness.cli)
    assert main([*COMMANDS[command], "--out", str(out)]) == 130
    assert _snapshot(out) == earlier and sorted(p.name for p in tmp_path.iterdir()) == ["out"]


_KILLED_AT_SECOND_FILE = """
import os, signal, sys
from harness import outputs
real, calls = outputs.follow_umask, []
def killed(path):
    calls.append(path)
    if len(calls) == 2:
        os.kill(os.getpid(), signal.{signal})
    real(path)
outputs.follow_umask = killed
from harness.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("command", _command_ids(COMMANDS))
def test_a_full_disk_or_a_kill_in_the_write_phase_leaves_the_earlier_set_whole(tmp_path, monkeypatch, capsys, command):
    """Over an earlier set: a full disk at the second file (one sentence, exit 2), then SIGKILL (and, on the
    quick commands, SIGTERM) at the second file in a child; the earlier set whole each time, and the next
    command writing there leaves no debris."""
    out, earlier = _earlier_set(tmp_path, command)
    capsys.readouterr()
    with monkeypatch.context() as patched:
        _fault_at_second_file(patched, OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))
        assert main([*COMMANDS[command], "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert "No space left on device" in error and error.count("\n") == 1 and "Traceback" not in error
    assert _snapshot(out) == earlier and sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    for name in ("SIGKILL", "SIGTERM"):
        if name == "SIGTERM" and command not in QUICK:
            continue
        ended = subprocess.run([sys.executable, "-c", _KILLED_AT_SECOND_FILE.format(signal=name),
                                *COMMANDS[command], "--out", str(out)], cwd=REPO, capture_output=True, text=True,
                               timeout=600)
        assert ended.returncode == (-signal.SIGKILL if name == "SIGKILL" else 130), ended.stderr
        assert "Traceback" not in ended.stderr
        visible = {k: v for k, v in _snapshot(out).items() if not any(part.startswith(".") for part in Path(k).parts)}
        assert visible == earlier, f"{name} mixed the sets"
    finish_killed_sets(out)  # what the next command writing there does first
    finish_killed_folder(out)  # and the next assessment, whose report folder's stage lies beside it
    assert _snapshot(out).keys() >= earlier.keys() and sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert not [p for p in out.rglob(".*")], "debris left"


def test_a_set_replaces_the_earlier_one_whole(tmp_path):
    (tmp_path / "run.csv").write_text("earlier")
    (tmp_path / "run.png").write_text("earlier")
    (tmp_path / "notes.txt").write_text("the user's")
    with output_set(tmp_path, ("run.csv", "run.json", "run.png")):
        for name in ("run.csv", "run.json"):
            with whole(tmp_path / name) as temporary:
                temporary.write_text("new")
        assert (tmp_path / "run.csv").read_text() == "earlier" and not (tmp_path / "run.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "run.csv", "run.json"]
    assert (tmp_path / "run.csv").read_text() == "new"


def test_a_set_within_a_set_is_one_set(tmp_path):
    with pytest.raises(RuntimeError):
        with output_set(tmp_path, ("*.csv",)):
            with output_set(tmp_path / "sub", ("a.csv",)):
                with whole(tmp_path / "sub" / "a.csv") as temporary:
                    temporary.write_text("inner")
            raise RuntimeError("the outer command failed")
    assert not list(tmp_path.rglob("*.csv")) and not list(tmp_path.iterdir())


def test_a_set_killed_among_its_moves_is_finished_by_the_next_command(tmp_path):
    """SIGKILL cannot be held: a set killed after its manifest was written is finished, one killed before it is
    dropped, by whichever command next writes into the folder."""
    (tmp_path / "history.csv").write_text("earlier")
    (tmp_path / "map.png").write_text("earlier")
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    taken = tmp_path / f".b747-set.{pid}.taken"
    taken.mkdir()
    (taken / "history.csv").write_text("new")
    (taken / "manifest.json").write_text(json.dumps({"owned": ["history.csv", "map.png"], "written": ["history.csv",
                                                                                                     "map.png"]}))
    (tmp_path / "map.png").write_text("new")  # moved before the kill
    dropped = tmp_path / f".b747-set.{pid}.dropped"
    dropped.mkdir()
    (dropped / "other.csv").write_text("half")
    (tmp_path / f".history.csv.{pid}.abc.csv").write_text("")  # a writer's temporary, killed
    finish_killed_sets(tmp_path)
    with whole(tmp_path / "history.csv") as temporary:
        temporary.write_text("newer")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["history.csv", "map.png"]
    assert (tmp_path / "map.png").read_text() == "new"


def test_files_and_folders_follow_the_umask(tmp_path):
    previous = os.umask(0o022)
    try:
        outputs._umask.cache_clear()
        with whole(tmp_path / "table.csv") as temporary:
            temporary.write_text("x")
        with staged_folder(tmp_path / "report") as stage:
            with whole(stage / "index.html") as temporary:
                temporary.write_text("x")
        with output_set(tmp_path / "runs", ("*.csv",)):
            with whole(tmp_path / "runs" / "sub" / "a.csv") as temporary:
                temporary.write_text("x")
        modes = {p.name: p.stat().st_mode & 0o777 for p in tmp_path.rglob("*")}
    finally:
        os.umask(previous)
        outputs._umask.cache_clear()
    assert modes == {"table.csv": 0o644, "report": 0o755, "index.html": 0o644, "runs": 0o755, "sub": 0o755,
                     "a.csv": 0o644}


def test_a_set_that_cannot_be_staged_says_where(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(HarnessError, match=f"Cannot write into {blocker}"):
        with output_set(blocker / "out", ("*",)):
            pass


@pytest.mark.parametrize("command", [
    ["clear", "--controller", "ndi-pi", "--budget", "3"], ["run", "--duration-s", "1e-300"],
    ["tune", "--controller", "ndi-pi", "--param", "Kp=2:1"], ["linear", "--point", "nowhere"],
    ["crosscheck", "--point", "nowhere"], ["margins", "--controller", "ndi-pi", "--channel", "flaps"],
], ids=lambda c: c[0])
def test_a_refused_command_makes_no_out_folder(tmp_path, capsys, command):
    out = tmp_path / "never_made" / "deeper"
    assert main([*command, "--out", str(out)]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and not (tmp_path / "never_made").exists()


def test_a_refused_command_with_outside_code_makes_no_out_folder(tmp_path, capsys):
    plug_in = tmp_path / "plug.py"
    plug_in.write_text("from controllers.base import Controller\n\nclass P(Controller):\n    name = 'p'\n\n"
                       "    def update(self, t, state, command):\n        return 0.0, 0.0, 0.0\n")
    out = tmp_path / "never_made"
    assert main(["run", "--controller", f"{plug_in}:P", "--duration-s", "1e-300", "--out", str(out)]) == 2
    assert "shorter than the step" in capsys.readouterr().err and not out.exists()
