"""Independent work spread over the machine's cores: each share in a forked child of its own
(harness.containment.Child), at most one child per core; the answers come back in order. And a Dask client
(``dask_client``) for the commands that deal their work over a cluster.

Forking shares the parent's memory as it is, so a share may be any callable over any data, closures
included; only its answer is pickled back. Used where the work is independent and the answers do not
depend on where they were computed: the assessment's batches, its equivalent-system fits and its
figures. A share whose process dies (a signal: the out-of-memory killer's SIGKILL) is run once more; one that
raises, or dies again, is one sentence (HarnessError), or with ``on_failure`` the caller's to record.

A scheduler address is refused in one sentence within SCHEDULER_TIMEOUT_S unless a Dask scheduler greets at it:
the greeting is read on a socket of its own first, since Dask's own connect waits for it without a limit. A
local cluster's worker processes leave Ctrl-C to the command (which closes the cluster) and write nothing to its
stderr; interrupted or failed, the client and the cluster are closed with distributed's loggers silenced.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import signal
import socket
import struct
import sys
import threading
import time
from typing import Callable, Iterator, Sequence
from urllib.parse import urlsplit

from harness.containment import Child, wait_any
from harness.errors import HarnessError

SCHEDULER_TIMEOUT_S = 10.0  # how long a Dask scheduler may take to answer
CLOSE_TIMEOUT_S = 10.0  # how long closing the client and a local cluster may take
MAX_GREETING_BYTES = 1 << 16  # a Dask scheduler's greeting is about 60 bytes
ACCEPTED = "give a running Dask scheduler's address, tcp://HOST:PORT, or local for a cluster on this machine"


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def shares(items: Sequence, n: int) -> list[list]:
    """``items`` dealt into at most ``n`` non-empty shares of consecutive items, as even as can be."""
    n = max(1, min(n, len(items)))
    bounds = [round(i * len(items) / n) for i in range(n + 1)]
    return [list(items[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]


def map_forked(function: Callable, items: Sequence, workers: int | None = None,
               on_answer: Callable | None = None, on_failure: Callable | None = None) -> list:
    """``[function(item) for item in items]``, each item in a forked child, at most ``workers`` (default:
    the cores) at once; in this process when one worker would do. ``on_answer(index, answer)`` as each
    answer arrives. A child that dies is run once more. An item that fails (it raised, its child died twice;
    in this process: it raised OSError) is a HarnessError saying which item and how (a HarnessError it raised,
    e.g. a file it could not write, as it said it), unless ``on_failure(index, reason)`` gives its answer."""
    workers = cores() if workers is None else workers
    if workers <= 1 or len(items) <= 1:
        answers = []
        for index, item in enumerate(items):
            try:
                answers.append(function(item))
            except (HarnessError, OSError) as exc:
                if on_failure is None and isinstance(exc, HarnessError):
                    raise
                answers.append(_failed(index, len(items), f"{type(exc).__name__}: {exc}", on_failure))
            except Exception as exc:
                if on_failure is None:
                    raise
                answers.append(on_failure(index, f"{type(exc).__name__}: {exc}"))
            if on_answer is not None:
                on_answer(index, answers[-1])
        return answers
    answers: list = [None] * len(items)
    pending = list(enumerate(items))
    lost: set[int] = set()
    running: dict[int, Child] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                index, item = pending.pop(0)
                running[index] = Child(function, (item,), daemon=False)  # a share may contain outside code
            wait_any(list(running.values()))
            for index, child in list(running.items()):
                outcome = child.poll()
                if outcome is None:
                    continue
                del running[index]
                child.kill()  # already ended: its process reaped, its pipe closed
                if outcome.died and index not in lost:  # lost once (the OOM killer, a signal): run again
                    lost.add(index)
                    pending.insert(0, (index, items[index]))
                    continue
                if outcome.failure is None:
                    answers[index] = outcome.value
                else:
                    twice = " twice" if outcome.died else ""
                    answers[index] = _failed(index, len(items), f"{outcome.failure}{twice}", on_failure)
                if on_answer is not None:
                    on_answer(index, answers[index])
    finally:
        for child in running.values():
            child.kill()
    return answers


def _failed(index: int, total: int, reason: str, on_failure: Callable | None):
    """The answer ``on_failure`` gives a failed item, or the HarnessError that says it failed."""
    if on_failure is not None:
        return on_failure(index, reason)
    if reason.startswith("HarnessError: "):  # its own sentence: what it could not read or write
        raise HarnessError(reason.removeprefix("HarnessError: "))
    if "SIGKILL" in reason:
        reason += " (as the out-of-memory killer ends a process: try fewer cores, or a smaller job)"
    raise HarnessError(f"Share {index + 1} of {total} of the work failed: {reason.rstrip('.')}; nothing of it was kept.")


def scheduler_address(scheduler: str) -> tuple[str, int]:
    """The host and port of a scheduler address (tcp://HOST:PORT, or HOST:PORT), or refused in one sentence."""
    scheme, sep, _ = scheduler.partition("://")
    if sep and scheme != "tcp":
        raise HarnessError(f"--scheduler {scheduler} is not accepted: the harness speaks tcp:// to a scheduler, "
                           f"not {scheme}://; {ACCEPTED}.")
    try:
        parts = urlsplit(scheduler if sep else f"tcp://{scheduler}")
        host, port = parts.hostname, parts.port
    except ValueError:
        host = port = None
    if not host or port is None or not 0 < port < 65536 or parts.path not in ("", "/") or parts.query:
        raise HarnessError(f"--scheduler {scheduler} is not accepted: it is not a host and a port; {ACCEPTED}.")
    return host, port


def check_scheduler(scheduler: str, timeout_s: float = SCHEDULER_TIMEOUT_S) -> None:
    """Refuse (HarnessError, within ``timeout_s``) an address where no Dask scheduler greets: nothing listens, a
    peer that stays silent, or one that speaks something else (an HTTP server, random bytes)."""
    host, port = scheduler_address(scheduler)
    said: list[str | None] = []
    thread = threading.Thread(target=lambda: said.append(_greeting(host, port, timeout_s)),
                              name="b747-harness scheduler check", daemon=True)  # name resolution has no timeout
    thread.start()
    thread.join(timeout_s + 0.5)
    problem = said[0] if said else f"it did not answer within {timeout_s:g} s"
    if problem is not None:
        raise HarnessError(f"Cannot reach the Dask scheduler at {scheduler}: {problem}; {ACCEPTED}.")


def _greeting(host: str, port: int, timeout_s: float) -> str | None:
    """None when the peer at ``host:port`` greets as a Dask scheduler does (its handshake: one frame of msgpack
    naming its pickle protocol), else what it did instead, in words."""
    from distributed.protocol.core import dumps, loads
    from distributed.protocol.utils import pack_frames, unpack_frames

    foreign = "what it sent is not a Dask scheduler's greeting"
    deadline = time.monotonic() + timeout_s
    try:
        with socket.create_connection((host, port), timeout=max(deadline - time.monotonic(), 0.01)) as sock:
            (size,) = struct.unpack("Q", _receive(sock, 8, deadline))  # Dask's framing: native byte order
            if not 16 <= size <= MAX_GREETING_BYTES:
                return foreign
            frames, missing = unpack_frames(_receive(sock, size, deadline), partial=True)
            info = None if missing else loads(frames, deserialize=False)
            if not isinstance(info, dict) or "pickle-protocol" not in info:
                return foreign
            with contextlib.suppress(Exception):  # greeted back, the scheduler logs no half-open connection
                ours = pack_frames(dumps({"compression": None, "python": tuple(sys.version_info[:3]),
                                          "pickle-protocol": pickle.HIGHEST_PROTOCOL}))
                sock.sendall(struct.pack("Q", len(ours)) + ours)
            return None
    except socket.timeout:
        return f"it did not answer within {timeout_s:g} s"
    except EOFError:
        return "it closed the connection without a Dask scheduler's greeting"
    except OSError as exc:
        return (exc.strerror or str(exc) or type(exc).__name__).rstrip(".").lower()
    except Exception:  # noqa: BLE001 - whatever bytes it sent: framing or msgpack that does not decode
        return foreign


def _receive(sock: socket.socket, n: int, deadline: float) -> bytes:
    data = bytearray()
    while len(data) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise socket.timeout
        sock.settimeout(left)
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise EOFError
        data += chunk
    return bytes(data)


def dask_setup(worker) -> None:
    """Run by each worker process of a local cluster (a Dask preload) as it starts: Ctrl-C at the terminal is the
    command's to handle (it closes the cluster), and what the process writes is not the command's."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    _stderr_to_null()


def _stderr_to_null() -> int:
    """File descriptor 2 pointed at /dev/null; the one it was, duplicated (to put back)."""
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 2)
    os.close(null)
    return saved


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """This process's stderr to /dev/null meanwhile: the processes it starts keep it (a local cluster's workers,
    which thus print nothing even before their preload runs)."""
    sys.stderr.flush()
    saved = _stderr_to_null()
    try:
        yield
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)


def _local_cluster(workers: int):
    from distributed import LocalCluster

    try:
        with _quiet_stderr():
            return LocalCluster(n_workers=max(workers, 1), threads_per_worker=1, processes=True,
                                dashboard_address=":0", silence_logs=logging.ERROR, preload=[__name__])
    except Exception as exc:
        raise HarnessError(f"Cannot start a local Dask cluster of {max(workers, 1)} worker(s): "
                           f"{type(exc).__name__}: {_first_line(exc)}.") from None


def _first_line(exc: BaseException) -> str:
    """The first sentence of what an exception says."""
    try:
        text = str(exc).strip()
    except Exception:  # noqa: BLE001 - an exception whose message cannot be made
        text = ""
    return (text.splitlines()[0].split(". ")[0] if text else type(exc).__name__).rstrip(".")  # its first sentence


def silence_distributed() -> None:
    """distributed's, tornado's and asyncio's loggers (each of their own level too) say nothing more: what the
    cancelled futures, the closing comms and the dying tasks log on an interrupted or failed command is noise."""
    for name in ["distributed", "asyncio", "tornado", *logging.root.manager.loggerDict]:
        if name.split(".")[0] in ("distributed", "asyncio", "tornado"):
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)


@contextlib.contextmanager
def dask_client(scheduler: str, workers: int) -> Iterator:
    """A Dask client on the scheduler at ``scheduler`` (tcp://HOST:PORT), or on a LocalCluster of ``workers``
    single-threaded worker processes for ``local``; closed (with its cluster) on leaving. A scheduler that
    does not greet within SCHEDULER_TIMEOUT_S, a cluster that does not start, and work the cluster lost (a worker
    killed again and again, the scheduler gone) are each one sentence (HarnessError)."""
    if scheduler != "local":
        check_scheduler(scheduler)
    from distributed import Client
    from distributed.deploy.spec import SpecCluster

    instances = getattr(SpecCluster, "_instances", set())
    before = set(instances)
    cluster = client = None
    quiet = False
    try:
        if scheduler == "local":
            cluster = _local_cluster(workers)
        try:
            client = _client_within(Client, cluster if cluster is not None else scheduler, scheduler)
        except HarnessError:
            raise
        except Exception as exc:
            raise HarnessError(f"Cannot reach the Dask scheduler at {scheduler} within {SCHEDULER_TIMEOUT_S:g} s "
                               f"({type(exc).__name__}: {_first_line(exc)}); {ACCEPTED}.") from None
        try:
            yield client
        except Exception as exc:
            if type(exc).__module__.split(".")[0] != "distributed":
                raise
            raise HarnessError(f"The Dask cluster ({scheduler}) lost the work: {type(exc).__name__}: "
                               f"{_first_line(exc)}.") from None
    except BaseException:
        # interrupted (Ctrl-C, SIGTERM) or failed: the command says in one sentence what happened
        silence_distributed()
        quiet = True
        raise
    finally:
        _close(client, [cluster] if cluster is not None else [c for c in list(instances) if c not in before], quiet)


def _client_within(client_type, target, scheduler: str):
    """``client_type(target)`` made in a thread of its own and waited for SCHEDULER_TIMEOUT_S (and a little): Dask's
    own timeout does not cover the handshake after the connection, where a scheduler that greeted once and then
    stalls would hold the command for ever."""
    made: list = []

    def make():
        try:
            made.append(client_type(target, timeout=f"{SCHEDULER_TIMEOUT_S:g}s"))
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting thread
            made.append(exc)

    thread = threading.Thread(target=make, daemon=True, name="b747-dask-client")
    thread.start()
    thread.join(SCHEDULER_TIMEOUT_S + 5.0)
    if not made:
        raise HarnessError(f"The Dask scheduler at {scheduler} did not finish its handshake within "
                           f"{SCHEDULER_TIMEOUT_S:g} s; {ACCEPTED}.")
    if isinstance(made[0], BaseException):
        raise made[0]
    return made[0]


def _close(client, clusters: list, quiet: bool) -> None:
    """The client, then the clusters, closed; on the way out of a failure whatever closing raises is dropped, and a
    cluster that would not close is left to the end of the command (not closed again at exit, with tracebacks)."""
    from distributed.deploy.spec import SpecCluster

    try:
        for thing in ([client] if client is not None else []) + clusters:
            try:
                thing.close(timeout=CLOSE_TIMEOUT_S)
            except Exception:
                if not quiet:
                    silence_distributed()
                    quiet = True
    except BaseException:  # Ctrl-C again while closing: the command ends now, the workers with it
        silence_distributed()
        raise
    finally:
        for cluster in clusters:
            getattr(SpecCluster, "_instances", set()).discard(cluster)
