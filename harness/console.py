"""Where the harness's own words go: its output (``out``) and its messages (``err``), through ``say``.

A command that runs outside code runs in a child process (harness.containment.run_command); there its own words
are kept (``keep``) and handed to the parent to print, while the process's stdout and stderr, whatever writes
to them (outside code's prints, JSBSim's console, Python's warnings), go to a log beside the outputs
(``divert``): never into the command's own output.
"""

from __future__ import annotations

import io
import os
import sys

_OWN: dict[str, io.StringIO | None] = {"out": None, "err": None}


def _stream(kind: str):
    """The harness's own output ("out") or messages ("err"): kept ones (``keep``), else the process's."""
    return _OWN[kind] or getattr(sys, f"std{kind}")


def out():
    return _stream("out")


def err():
    return _stream("err")


def say(*parts, err: bool = False, **options) -> None:
    """print, to the harness's own output (or its messages, ``err=True``)."""
    print(*parts, file=_stream("err" if err else "out"), **options)


def keep() -> None:
    """From now on, keep the harness's own words in this process, for ``kept``."""
    _OWN.update(out=io.StringIO(), err=io.StringIO())


def kept() -> tuple[str, str]:
    """The words kept since ``keep``: (output, messages)."""
    return tuple(stream.getvalue() if stream is not None else "" for stream in (_OWN["out"], _OWN["err"]))


def divert(log_path) -> None:
    """Send this process's stdout and stderr (the file descriptors and Python's streams) to ``log_path``,
    appended to."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    fd = os.open(str(log_path), os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    sys.stdout = open(1, "w", buffering=1, encoding="utf-8", errors="replace", closefd=False)
    sys.stderr = open(2, "w", buffering=1, encoding="utf-8", errors="replace", closefd=False)
    sys.stdout._b747_shielded = True  # the log takes library output too: shield_stdout leaves it


def shield_stdout() -> None:
    """Keep library code that writes to file descriptor 1 itself (what JSBSim's C++ prints directly; its
    logger's messages, which go through Python's ``sys.stdout``, the JSBSim backend takes itself) out of the
    command's output: Python's ``sys.stdout`` moves to a duplicate of the descriptor and the descriptor itself to
    the null device. Nothing when ``sys.stdout`` is not a descriptor (a test's capture) or in a diverted child."""
    try:
        descriptor = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return
    if descriptor != 1 or getattr(sys.stdout, "_b747_shielded", False):
        return
    sys.stdout.flush()
    own = open(os.dup(1), "w", buffering=1, encoding=sys.stdout.encoding or "utf-8", errors="replace")
    own._b747_shielded = True
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.close(null)
    sys.stdout = own
