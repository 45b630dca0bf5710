"""Faults around the cluster and the cores: a scheduler address where no Dask scheduler greets, a local cluster
interrupted, a share whose process is killed or cannot write, a sweep spec that is not a small regular file, a
plug-in that does not load within the sweep's time limit."""

import errno
import os
import pickle
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from harness.cli import main
from harness.errors import HarnessError
from harness.parallel import check_scheduler, dask_client, map_forked
from harness.sweep.spec import MAX_SPEC_BYTES, load_spec

REPO = Path(__file__).resolve().parents[1]
SPEC = """
[sweep]
name = "faults"
duration_s = 2.0
batch_size = 2

[[controllers]]
name = "do-smc-p"

[points]
names = ["cruise", "climb"]
"""


def dask_greeting() -> bytes:
    """What a Dask scheduler sends first on a connection (its handshake), framed as Dask frames it."""
    from distributed.protocol.core import dumps
    from distributed.protocol.utils import pack_frames

    packed = pack_frames(dumps({"compression": None, "python": tuple(sys.version_info[:3]),
                                "pickle-protocol": pickle.HIGHEST_PROTOCOL}))
    return struct.pack("Q", len(packed)) + packed


class Server:
    """A local TCP server that accepts and then, per connection, stays silent, sends ``reply`` or closes; ``once``:
    replies to the first connection only, and stays silent on the others."""

    def __init__(self, reply: bytes | None = None, close: bool = False, once: bool = False):
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.reply, self.close, self.once, self.connections = reply, close, once, []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                connection, _ = self.sock.accept()
            except OSError:
                return
            self.connections.append(connection)
            if self.reply is not None and not (self.once and len(self.connections) > 1):
                connection.sendall(self.reply)
            if self.close:
                connection.close()

    def stop(self):
        self.sock.close()
        for connection in self.connections:
            connection.close()


def refused(call, limit_s: float = 30.0):
    """The HarnessError ``call`` raises, asserting it came within a generous bound."""
    start = time.monotonic()
    with pytest.raises(HarnessError) as caught:
        call()
    assert time.monotonic() - start < limit_s
    return str(caught.value)


@pytest.mark.parametrize("server, said", [
    (dict(), "did not answer within 1 s"),
    (dict(reply=os.urandom(4096)), "not a Dask scheduler's greeting"),
    (dict(reply=b"\xff" * 8 + b"more"), "not a Dask scheduler's greeting"),  # a length of 16 EiB
    (dict(reply=b"HTTP/1.0 400 Bad Request\r\n\r\n", close=True), "not a Dask scheduler's greeting"),
    (dict(close=True), "closed the connection"),
])
def test_an_address_where_no_dask_scheduler_greets_is_refused_in_one_sentence(server, said):
    server = Server(**server)
    try:
        message = refused(lambda: check_scheduler(server.address, timeout_s=1.0))
    finally:
        server.stop()
    assert said in message and server.address in message and "tcp://HOST:PORT" in message and "\n" not in message


def test_a_dask_scheduler_s_greeting_passes_the_check():
    server = Server(reply=dask_greeting())
    try:
        check_scheduler(server.address, timeout_s=5.0)
    finally:
        server.stop()


@pytest.mark.parametrize("address, said", [
    ("ucx://127.0.0.1:8786", "not ucx://"), ("tls://127.0.0.1:8786", "not tls://"),
    ("tcp://127.0.0.1", "not a host and a port"), ("tcp://127.0.0.1:99999", "not a host and a port"),
    ("tcp://127.0.0.1:1", "connection refused"),
])
def test_a_sweep_refuses_a_scheduler_address_before_any_work(tmp_path, capsys, address, said):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--scheduler", address, "--quiet"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, "one sentence, and nothing said of a sweep that does not start"
    assert said in lines[0] and address in lines[0] and "or local" in lines[0] and not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.parametrize("command", [["sweep", "SPEC", "--quiet"], ["clear", "--controller", "do-smc-p", "--budget", "200"]])
def test_a_silent_scheduler_is_refused_within_the_documented_time(tmp_path, capsys, command):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    server = Server()
    try:
        start = time.monotonic()
        code = main([str(spec) if a == "SPEC" else a for a in command] + ["--out", str(tmp_path / "out"),
                                                                          "--scheduler", server.address])
        assert time.monotonic() - start < 30.0  # 10 s promised
    finally:
        server.stop()
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "did not answer within 10 s" in err[0]


def _die(item):
    marker, always = item
    if always or not marker.exists():
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)  # as the out-of-memory killer ends a process
    return "done"


def test_a_share_killed_once_is_run_again_and_killed_twice_is_one_sentence(tmp_path):
    items = [(tmp_path / "a", False), (tmp_path / "b", False), (tmp_path / "c", False)]
    assert map_forked(_die, items, workers=2) == ["done"] * 3
    message = refused(lambda: map_forked(_die, [(tmp_path / "d", False), (tmp_path / "e", True)], workers=2))
    assert message.startswith("Share 2 of 2") and "SIGKILL twice" in message and "out-of-memory" in message
    recorded = map_forked(_die, [(tmp_path / "f", True), (tmp_path / "g", False)], workers=2,
                          on_failure=lambda index, reason: f"failed: {reason}")
    assert recorded == ["failed: its process was killed by signal SIGKILL twice", "done"]


def _full_disk(item):
    if item == "harness":
        raise HarnessError(f"Cannot write {item}.png: No space left on device.")
    if item == "os":
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "figure.png")
    return item


@pytest.mark.parametrize("workers", [1, 2])
def test_a_share_that_cannot_write_is_one_sentence_naming_what(workers):
    assert refused(lambda: map_forked(_full_disk, ["x", "harness"], workers=workers)) == \
        "Cannot write harness.png: No space left on device."
    message = refused(lambda: map_forked(_full_disk, ["x", "os"], workers=workers))
    assert message.startswith("Share 2 of 2 of the work failed: OSError") and "No space left on device" in message
    assert "figure.png" in message


def _in_time(call, limit_s: float = 30.0):
    """``call()``'s HarnessError message, from a thread that must end within ``limit_s`` (a FIFO read must not hang)."""
    said = []

    def run():
        try:
            call()
        except HarnessError as exc:
            said.append(str(exc))

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(limit_s)
    assert not thread.is_alive(), "still reading"
    return said[0]


def test_a_spec_that_is_not_a_small_regular_file_is_refused(tmp_path, capsys):
    fifo = tmp_path / "spec.fifo"
    os.mkfifo(fifo)
    big = tmp_path / "big.toml"
    big.write_text(SPEC + "#" * MAX_SPEC_BYTES)
    for path, said in ((fifo, "not a regular file"), (Path("/dev/zero"), "not a regular file"),
                       (tmp_path, "Is a directory"), (big, "larger than 1 MiB")):
        assert said in _in_time(lambda: load_spec(path))
    assert main(["sweep", str(fifo), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a regular file" in err[0]


def test_a_plug_in_that_does_not_load_within_the_sweep_s_time_limit_is_refused(tmp_path):
    plug_in = tmp_path / "slow_law.py"
    plug_in.write_text("import time\ntime.sleep(120)\nfrom controllers.open_loop import OpenLoop as Slow\n")
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace('name = "do-smc-p"', f'name = "{plug_in}:Slow"').replace(
        "batch_size = 2", "batch_size = 2\ntime_limit_s = 1.0"))
    message = refused(lambda: load_spec(spec), limit_s=60.0)
    assert "did not load within sweep.time_limit_s = 1 s" in message


@pytest.mark.slow
def test_a_local_cluster_s_workers_leave_ctrl_c_to_the_command_and_its_lost_work_is_one_sentence():
    from distributed.scheduler import KilledWorker

    def worker_state():
        ignored = int(next(line for line in open("/proc/self/status") if line.startswith("SigIgn")).split()[1], 16)
        return bool(ignored & (1 << (signal.SIGINT - 1))), os.readlink("/proc/self/fd/2")

    with pytest.raises(HarnessError, match=r"The Dask cluster \(local\) lost the work: KilledWorker"):
        with dask_client("local", 1) as client:
            assert list(client.run(worker_state).values()) == [(True, os.devnull)]
            raise KilledWorker("a-task", SimpleNamespace(address="tcp://127.0.0.1:1"), 3)


@pytest.mark.slow
def test_ctrl_c_at_the_terminal_ends_a_sweep_on_a_local_cluster_in_its_sentence_alone(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace('names = ["cruise", "climb"]', 'mach = [0.5, 0.6, 0.7, 0.8]\n'
                                 'altitude_ft = [10000, 20000, 30000]\n[uncertainty]\nsamples = 20'))
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    process = subprocess.Popen([sys.executable, "-m", "harness", "sweep", str(spec), "--out", str(out), "--scheduler",
                                "local", "--workers", "2", "--quiet"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not list((out / "parts").glob("*.parquet")) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)  # the cluster is up and units are done
    os.killpg(process.pid, signal.SIGINT)  # the terminal's Ctrl-C: to the command and its cluster's processes alike
    _, err = process.communicate(timeout=120)
    lines = [line for line in err.splitlines() if line.strip()]
    assert process.returncode == 130 and "Traceback" not in err and "Error" not in err, err
    assert lines[-1].startswith("interrupted: finished cases are stored in") and len(lines) == 2, err


def test_a_lost_share_inside_the_clearance_s_search_is_its_sentence_not_scipy_s(monkeypatch):
    """scipy's optimiser re-raises its objective's errors as a RuntimeError ("The map-like callable ..."): the
    share's one sentence comes out as itself (harness.errors.said_through), from clear's search and tune's."""
    from harness.assess import clearance
    from harness.errors import HarnessError
    from harness.scenarios import scenario_by_name

    def lost(*args, **kwargs):
        raise HarnessError("Share 1 of 2 of the work failed: its process was killed by signal SIGKILL twice.")

    monkeypatch.setattr(clearance, "evaluate", lost)
    criteria = clearance.resolve_criteria("overshoot_ss_pct", "q-step")
    with pytest.raises(HarnessError, match="Share 1 of 2") as raised:
        clearance.search(lambda: None, clearance.Space((0.5, 0.8), (20000.0, 30000.0)), scenario_by_name("q-step"), 20, 0,
                         criteria)
    assert raised.value.__cause__ is None and raised.value.__suppress_context__


@pytest.mark.slow
def test_a_scheduler_that_greets_and_then_stalls_is_refused_within_the_documented_time():
    from harness.parallel import SCHEDULER_TIMEOUT_S, dask_client

    server = Server(reply=dask_greeting(), once=True)  # the probe's greeting, then a stall
    try:
        def connect():
            with dask_client(server.address, 1):
                pass
        message = refused(connect, limit_s=SCHEDULER_TIMEOUT_S + 20.0)
    finally:
        server.stop()
    assert "did not finish its handshake" in message and server.address in message
