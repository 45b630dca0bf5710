"""What outside code starts ends with the harness, however the harness ends (harness.containment runs the code).

The command's process is a subreaper (Linux): every orphan of its children is re-parented to it, and
``end_descendants`` kills whatever of them is left when the command ends. A harness killed outright (SIGKILL) does
not get there, and the parent-death signal its children die by is not inherited across a fork: so a child of
outside code (harness.containment.Child with a log) is named ``b747:<harness pid>``, a name its forks inherit, and
puts ``MARKER`` in its environment, which the programs it and they start inherit; and the first such child of a
command starts a watchdog, a process in a session of its own (a kill of the harness's process group spares it) that
waits for the harness's end and then kills every process so named or marked (``end_marked``). The same start first
kills those left by harnesses that are gone with their watchdog. What escapes: a process that renames itself and
starts a program with an environment of its own, without the mark.
"""

from __future__ import annotations

import ctypes
import os
import re
import signal
import time

MARKER = "B747_HARNESS_OUTSIDE_CODE"  # in outside code's environment: "<harness pid>-<its start time>"
NAME_PREFIX = b"b747:"  # outside code's process name: the prefix and the harness's pid
_PR_SET_NAME = 15
_PR_SET_CHILD_SUBREAPER = 36
WATCH: dict = {}  # in a subreaper: "armed"; once outside code runs: the "token" and the watchdog's "pid" and "fd"


def prctl(option: int, value) -> None:
    """Linux's prctl; elsewhere nothing."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(option, value, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def become_subreaper() -> set[int]:
    """Make this process the subreaper of its descendants (Linux; elsewhere nothing), ready to start a watchdog once
    it runs outside code, and return the children it has now, which ``end_descendants`` leaves alone."""
    prctl(_PR_SET_CHILD_SUBREAPER, 1)
    WATCH.clear()
    WATCH["armed"] = True
    return set(_children())


def in_child(outside: bool) -> None:
    """In a freshly forked child: the watchdog's pipe closed (its end of file says the harness is gone, so only the
    harness holds it); a child of outside code of a watched harness named and marked (module doc)."""
    if "fd" in WATCH:
        os.close(WATCH.pop("fd"))
    WATCH.pop("armed", None)
    if outside and "token" in WATCH:
        prctl(_PR_SET_NAME, ctypes.c_char_p(NAME_PREFIX + WATCH["token"].split("-")[0].encode()))
        os.environ[MARKER] = WATCH["token"]


def _processes():
    """(pid, name, the fields of /proc/PID/stat after the name) of every process, from /proc (none where none)."""
    try:
        entries = os.listdir("/proc")
    except OSError:
        return
    for entry in entries:
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat", "rb") as stat:
                    name, _, fields = stat.read().partition(b" (")[2].rpartition(b")")
            except OSError:
                continue
            yield int(entry), name, fields.split()


def _children() -> list[int]:
    """This process's children."""
    me = os.getpid()
    return [pid for pid, _, fields in _processes() if int(fields[1]) == me]


def _start_time(pid: int) -> str | None:
    """When the process started (clock ticks after boot: with the pid, one process for ever); None when none."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as stat:
            return stat.read().rpartition(b")")[2].split()[19].decode()
    except (OSError, IndexError):
        return None


def _marker(pid: int) -> str | None:
    try:
        with open(f"/proc/{pid}/environ", "rb") as environ:
            found = re.search(rb"(?:^|\0)" + MARKER.encode() + rb"=([^\0]*)", environ.read())
    except OSError:
        return None
    return found[1].decode(errors="replace") if found else None


def _left_by(token: str | None, name: bytes, marker: str | None) -> bool:
    """Whether a process so named and marked is outside code's of the harness ``token``, or (None) of one gone."""
    if token is not None:
        return name == NAME_PREFIX + token.partition("-")[0].encode() or marker == token
    harness = name[len(NAME_PREFIX):].decode(errors="replace") if name.startswith(NAME_PREFIX) else None
    if harness is not None and harness.isdigit() and _start_time(int(harness)) is None:
        return True
    pid, _, start = (marker or "").partition("-")
    return pid.isdigit() and _start_time(int(pid)) != start


def end_marked(token: str | None = None) -> int:
    """Kill what outside code of the harness ``token`` left (every process named or marked for it: module doc); without
    ``token``, what outside code of any harness that is gone left. Round after round, as a killed process's children
    keep its name or mark; how many were killed."""
    me, ended = os.getpid(), 0
    for _ in range(20):
        found = [pid for pid, name, fields in _processes() if pid != me and fields[0] != b"Z"
                 and _left_by(token, name, _marker(pid))]
        for pid in found:
            try:
                os.kill(pid, signal.SIGKILL)
                ended += 1
            except OSError:
                pass
        if not found:
            break
        time.sleep(0.02)
    return ended


def watch(noted_during_fork) -> None:
    """In a subreaper about to run outside code, once a command: end what outside code of harnesses gone left, and
    start the watchdog, which waits for this process's end (the end of file of a pipe no child keeps) and then
    ``end_marked`` what its outside code left. ``noted_during_fork``: signals held while forking."""
    if not WATCH.get("armed") or "fd" in WATCH:
        return
    me = os.getpid()
    token = f"{me}-{_start_time(me)}"
    end_marked()
    read, write = os.pipe()
    held = signal.pthread_sigmask(signal.SIG_BLOCK, noted_during_fork)  # a Ctrl-C now is the harness's, after
    pid = os.fork()
    if pid == 0:
        try:
            os.setsid()
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
            prctl(_PR_SET_NAME, ctypes.c_char_p(b"b747-watchdog"))
            null = os.open(os.devnull, os.O_RDWR)
            for fd in (0, 1, 2):
                os.dup2(null, fd)
            os.closerange(3, read)  # no pipe of the harness's kept open by the watchdog
            os.closerange(read + 1, 1 << 16)
            while os.read(read, 4096):
                pass
            end_marked(token)
        finally:
            os._exit(0)
    signal.pthread_sigmask(signal.SIG_SETMASK, held)
    os.close(read)
    WATCH.update(pid=pid, fd=write, token=token)


def helper_processes() -> set[int]:
    """Processes of this one that outlive a command on purpose: multiprocessing's resource tracker."""
    from multiprocessing import resource_tracker

    pid = getattr(getattr(resource_tracker, "_resource_tracker", None), "_pid", None)
    return set() if pid is None else {pid}


def end_descendants(spared: set[int], rounds: int = 20) -> int:
    """Kill and reap every child of this process not in ``spared`` (what ``become_subreaper`` returned; the watchdog
    too), round after round, as each death re-parents the grandchildren to this subreaper; how many were ended."""
    if "fd" in WATCH:
        os.close(WATCH.pop("fd"))
    WATCH.clear()
    ended = 0
    for _ in range(rounds):
        left = [pid for pid in _children() if pid not in spared]
        if not left:
            break
        for pid in left:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for pid in left:
            try:
                os.waitpid(pid, 0)
                ended += 1
            except ChildProcessError:
                pass
        time.sleep(0.01)
    return ended
