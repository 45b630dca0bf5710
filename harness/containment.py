"""Outside code run where nothing it does can take the harness down: one forked child process per call.

A child runs one function (a case, or a sweep's work unit) and sends back its result through a pipe.
Whatever the code inside does, the parent survives and can say what happened: an exception (any, also
``SystemExit`` and ``KeyboardInterrupt``) comes back as a sentence; ``os._exit``, a signal (SIGSEGV,
abort) or the kernel's OOM killer is seen as the child's death with its exit status or signal; a child
that outlives its wall-time limit (a plug-in that swallows the in-process time-limit exception) is
killed. Children ignore Ctrl-C (the parent decides) and die with the parent, even by SIGKILL (Linux's
parent-death signal), so no worker is orphaned.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import wait

_PR_SET_PDEATHSIG = 1
# noted, not acted on, while the parent forks: a handler's exception raised during the fork's own handlers
# (logging's at-fork lock release, for one) is printed and dropped by Python, and a Ctrl-C with it
_NOTED_DURING_FORK = (signal.SIGINT, signal.SIGTERM)
CONTAINED = False  # True inside a child: the runner then also contains KeyboardInterrupt from a controller


def death_reason(exitcode: int | None) -> str:
    """The way a child ended, in words."""
    if exitcode is None:
        return "still running"
    if exitcode < 0:
        try:
            return f"was killed by signal {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"was killed by signal {-exitcode}"
    return f"exited with status {exitcode}"


def _die_with_parent(parent_pid: int) -> None:
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the parent's handlers still stop the children
        pass
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)


def _child_main(connection, parent_pid: int, function, args) -> None:
    global CONTAINED
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    CONTAINED = True
    try:
        message = ("ok", function(*args))
    except BaseException as exc:  # noqa: BLE001 - whatever outside code raises is the case's, not ours
        message = ("error", f"{type(exc).__name__}: {exc}")
    try:
        connection.send(message)
    finally:
        connection.close()
        os._exit(0)  # no atexit handlers, no flushing of the parent's inherited buffers


@dataclass
class Outcome:
    """What a child gave: ``value`` when it returned, else ``failure`` (a sentence) and ``died``."""

    value: object = None
    failure: str | None = None
    died: bool = False
    timed_out: bool = False


class Child:
    """One function running in a forked child process."""

    def __init__(self, function, args: tuple = (), time_limit_s: float | None = None, daemon: bool = True):
        """``daemon=False`` lets the child contain children of its own (it still dies with its parent)."""
        context = multiprocessing.get_context("fork")
        self._receive, send = context.Pipe(duplex=False)
        self.process = context.Process(target=_child_main, args=(send, os.getpid(), function, args), daemon=daemon)
        _start_noting_signals(self.process)
        send.close()
        self.deadline = None if time_limit_s is None else time.monotonic() + time_limit_s
        self.outcome: Outcome | None = None

    @property
    def waitables(self) -> list:
        return [self._receive, self.process.sentinel]

    def poll(self) -> Outcome | None:
        """The outcome once the child has answered, died or overrun its deadline; None while it runs."""
        if self.outcome is not None:
            return self.outcome
        if self._receive.poll():
            try:
                kind, payload = self._receive.recv()
            except (EOFError, OSError):
                pass  # died while sending: below
            else:
                self.process.join()
                self.outcome = Outcome(value=payload) if kind == "ok" else Outcome(failure=payload)
                return self.outcome
        if not self.process.is_alive():
            self.process.join()
            self.outcome = Outcome(failure=f"its process {death_reason(self.process.exitcode)}", died=True)
            return self.outcome
        if self.deadline is not None and time.monotonic() > self.deadline:
            self.kill()
            self.outcome = Outcome(failure="it ran past its wall-time limit and its process was killed",
                                   died=True, timed_out=True)
            return self.outcome
        return None

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self._receive.close()


def _start_noting_signals(process) -> None:
    """``process.start()`` with SIGINT and SIGTERM noted meanwhile, then raised again once the fork is done, to
    the handlers they were meant for (the first one noted; in the main thread, where handlers run)."""
    if threading.current_thread() is not threading.main_thread() or None in map(signal.getsignal, _NOTED_DURING_FORK):
        process.start()  # handlers are set in the main thread only, and one set outside Python cannot be put back
        return
    noted: list[int] = []
    previous = {signum: signal.signal(signum, lambda signum, frame: noted.append(signum))
                for signum in _NOTED_DURING_FORK}
    try:
        process.start()
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if noted:
        try:
            signal.raise_signal(noted[0])
        except BaseException:  # the Ctrl-C takes the new child with it
            process.kill()
            process.join()
            raise


def wait_any(children: list[Child], timeout_s: float = 1.0) -> None:
    """Block until one of the children answers or ends, or ``timeout_s`` passes (deadlines are checked by poll)."""
    waitables = [w for child in children for w in child.waitables]
    if waitables:
        wait(waitables, timeout=timeout_s)


def run_contained(function, args: tuple = (), time_limit_s: float | None = None, daemon: bool = True) -> Outcome:
    """Run ``function(*args)`` in a child and wait for its outcome; Ctrl-C kills the child and propagates.
    ``daemon=False`` lets the function deal work to children of its own (harness.parallel)."""
    child = Child(function, args, time_limit_s, daemon)
    try:
        while (outcome := child.poll()) is None:
            wait_any([child])
        return outcome
    finally:
        child.kill()
