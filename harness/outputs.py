"""Outputs: what one run writes (the contract of ``b747-harness run``): DIR/STEM.csv, the time histories
(``time_s``, every State field, the command signals); DIR/STEM.png, the main signals; DIR/STEM.json, the summary
(status, stop, envelope, metrics, metadata and the paths written). And how every command writes:

- its output folder checked before any work (``check_out_folder``), made only when the command writes;
- each file whole or absent (``whole``: written under a temporary name beside it and renamed into place, so a
  failure or a signal leaves the previous file or none);
- a command's files one set (``output_set``): staged in a hidden folder inside the output folder and moved into
  place together at the end, the earlier set's files that the new one does not write removed, so a folder
  never holds files of two runs of one command (of one run's stem); a failed or interrupted command leaves the
  earlier set as it was. Two commands that share files' names (tune's and clear's history.csv) are two sets:
  give them two folders. SIGTERM and
  Ctrl-C wait for the moves (microseconds); a SIGKILL among them is finished by the next command writing there;
- a report's whole folder staged and moved into place at the end (``staged_folder``);
- files and folders follow the umask, as any other program's would; debris of a killed command (its hidden
  temporaries and stages, named by its process id) removed by the next one that writes there."""
from __future__ import annotations

import contextlib
import contextvars
import functools
import glob
import json
import math
import os
import re
import shutil
import signal
import tempfile
import threading
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from harness.errors import HarnessError

if TYPE_CHECKING:
    from harness.results import Result


def json_safe(value):
    """``value`` with numpy numbers as Python numbers and non-finite floats as null."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def file_stem(text: str) -> str:
    """``text`` (a controller's name, an outside one's ``path.py:Class`` among them) as part of a file name: every
    character but letters, digits, '.', '-' and '_' made '_', so a '/' names no folder."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", text)


# every CSV's numbers: 12 significant figures, what the data hold, without binary-fraction artefacts
# (19.200000000000003 is 19.2)
CSV_FLOAT_FORMAT = "%.12g"


def check_out_folder(out, option: str = "--out", create: bool = True) -> Path:
    """The output folder, created if need be (``create``; else its parent must take it), refused in one
    sentence (before any work) when it cannot take files: given empty, a file, or not writable."""
    if str(out).strip() == "":
        raise HarnessError(f"{option} is empty; give a folder.")
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise HarnessError(f"{option} {out} is a file, not a folder; give a folder.")
    if create:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise HarnessError(f"{option} {out} cannot be made: {exc.strerror or exc}.") from None
    existing = folder if folder.exists() else next((p for p in folder.absolute().parents if p.exists()), Path("/"))
    if not os.access(existing, os.W_OK | os.X_OK):
        raise HarnessError(f"{option} {out} is not writable; give a folder you can write to.")
    return folder


@functools.cache
def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def follow_umask(path: Path) -> None:
    """``path`` given the mode a plain ``open`` or ``mkdir`` would (mkstemp's and mkdtemp's are private)."""
    os.chmod(path, (0o777 if path.is_dir() else 0o666) & ~_umask())


def _is_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _debris_of_the_dead(folder: Path, pattern: re.Pattern) -> list[Path]:
    """The entries of ``folder`` whose name ``pattern`` matches with a ``pid`` group naming a process that is gone."""
    try:
        entries = list(folder.iterdir())
    except OSError:
        return []
    found = []
    for entry in entries:
        match = pattern.fullmatch(entry.name)
        if match and int(match["pid"]) != os.getpid() and not _is_alive(int(match["pid"])):
            found.append(entry)
    return found


_ACTIVE_SET: contextvars.ContextVar[OutputSet | None] = contextvars.ContextVar("output_set", default=None)


@contextlib.contextmanager
def whole(path):
    """Yield a temporary path beside ``path`` (same suffix, so writers that go by it still do) to write the file
    to; renamed into place when the block ends without error, removed otherwise. Inside an ``output_set`` over
    the file's folder, "into place" is the set's stage. An OSError says which file."""
    path = Path(path)
    active = _ACTIVE_SET.get()
    target = active.staged(path) if active is not None else path
    pattern = re.compile(re.escape(f".{target.name}.") + r"(?P<pid>[0-9]+)\..*")
    for debris in _debris_of_the_dead(target.parent, pattern):
        with contextlib.suppress(OSError):
            debris.unlink()
    try:
        if active is not None:  # a subfolder of the set's folder: made in its stage
            target.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.", suffix=path.suffix or ".tmp",
                                             dir=target.parent)
    except OSError as exc:
        raise HarnessError(f"Cannot write {path}: {exc.strerror or exc}.") from None
    os.close(handle)
    try:
        yield Path(temporary)
        follow_umask(Path(temporary))
        os.replace(temporary, target)
    except OSError as exc:
        raise HarnessError(f"Cannot write {path}: {exc.strerror or exc}.") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)


_STAGE = re.compile(r"\.b747-set\.(?P<pid>[0-9]+)\..*")
_MANIFEST = "manifest.json"


class OutputSet:
    """The files one command writes into ``folder``: staged, then moved into place as one (``output_set``).
    ``owned``: glob patterns (relative to the folder) of the files a set of this command holds; the earlier
    set's files among them that the new set does not write are removed when it takes their place."""

    def __init__(self, folder: Path, owned: tuple[str, ...]):
        self.folder = Path(folder).absolute()
        self.owned = tuple(owned)
        self.stage: Path | None = None

    def staged(self, path: Path) -> Path:
        """Where ``path`` is written while the set is staged: its place in the stage when it lies in the folder."""
        path = Path(path).absolute()
        try:
            relative = path.relative_to(self.folder)
        except ValueError:
            return path
        return self.stage / relative

    def commit(self) -> None:
        """The manifest written (from then on the set is taken, by this process or the next), then the moves."""
        written = sorted(str(p.relative_to(self.stage)) for p in self.stage.rglob("*")
                         if p.is_file() and p.name != _MANIFEST)
        manifest = self.stage / _MANIFEST
        temporary = manifest.with_suffix(".partial")
        temporary.write_text(json.dumps({"owned": list(self.owned), "written": written}))
        os.replace(temporary, manifest)
        _take_place(self.folder, self.stage)


def _take_place(folder: Path, stage: Path) -> None:
    """Move a committed stage's files into ``folder``, remove the earlier set's others, remove the stage."""
    manifest = json.loads((stage / _MANIFEST).read_text())
    written = set(manifest["written"])
    for pattern in manifest["owned"]:
        for existing in list(folder.glob(pattern)):
            if existing.is_file() and str(existing.relative_to(folder)) not in written:
                existing.unlink()
    for relative in sorted(written):
        source = stage / relative
        if source.exists():  # else moved before a SIGKILL
            (folder / relative).parent.mkdir(parents=True, exist_ok=True)
            os.replace(source, folder / relative)
    shutil.rmtree(stage, ignore_errors=True)


def finish_killed_sets(folder: Path) -> None:
    """Stages left by a killed command in ``folder``: finished when the set was taken, else removed."""
    for stage in _debris_of_the_dead(Path(folder), _STAGE):
        if (stage / _MANIFEST).is_file():
            with contextlib.suppress(OSError, ValueError, KeyError):
                _take_place(Path(folder).absolute(), stage.absolute())
        shutil.rmtree(stage, ignore_errors=True)


@contextlib.contextmanager
def _signals_held():
    """SIGTERM and Ctrl-C held (delivered after the block) where Python can hold them: in the main thread."""
    held = {signal.SIGINT, signal.SIGTERM}
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextlib.contextmanager
def output_set(folder, owned: tuple[str, ...]):
    """Every file written (through ``whole``, so every writer of the harness) into ``folder`` within the block is
    staged; when the block ends without error the staged files take their place together and the files of an
    earlier set matching ``owned`` that this one did not write are removed. On an error or an interruption the
    stage is removed and the folder is as it was. The folder is made here, when the command writes. Within
    another set over the same folder (or one above it) the files are that set's."""
    active = _ACTIVE_SET.get()
    if active is not None and active.staged(Path(folder)) != Path(folder).absolute():  # a set within a set: one set
        yield active
        return
    the_set = OutputSet(folder, owned)
    try:
        the_set.folder.mkdir(parents=True, exist_ok=True)
        finish_killed_sets(the_set.folder)
        the_set.stage = Path(tempfile.mkdtemp(prefix=f".b747-set.{os.getpid()}.", dir=the_set.folder))
    except OSError as exc:
        raise HarnessError(f"Cannot write into {folder}: {exc.strerror or exc}.") from None
    token = _ACTIVE_SET.set(the_set)
    try:
        yield the_set
        _ACTIVE_SET.reset(token)
        token = None
        with _signals_held():
            the_set.commit()
    except OSError as exc:
        raise HarnessError(f"Cannot write into {folder}: {exc.strerror or exc}.") from None
    finally:
        if token is not None:
            _ACTIVE_SET.reset(token)
        shutil.rmtree(the_set.stage, ignore_errors=True)


def finish_killed_folder(out: Path) -> None:
    """What a killed ``staged_folder`` left beside ``out``: its stage removed; the earlier folder put back when
    the kill fell between the two moves."""
    killed = re.compile(re.escape(f".{out.name}.") + r"(partial|previous)-(?P<pid>[0-9]+)(-.*)?")
    for debris in sorted(_debris_of_the_dead(out.absolute().parent, killed), key=lambda p: "previous" not in p.name):
        if "previous" in debris.name and not out.exists():
            os.replace(debris, out)
        shutil.rmtree(debris, ignore_errors=True)


@contextlib.contextmanager
def staged_folder(out):
    """Yield an empty folder beside ``out`` to write a whole set of files into; when the block ends without error
    it takes ``out``'s place (the previous ``out`` removed), otherwise it is removed and ``out`` is as it was."""
    out = Path(out)
    out.absolute().parent.mkdir(parents=True, exist_ok=True)
    finish_killed_folder(out)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-{os.getpid()}-", dir=out.absolute().parent))
    follow_umask(stage)
    try:
        yield stage
        previous = out.parent / f".{out.name}.previous-{os.getpid()}"
        if out.exists():
            os.replace(out, previous)
        os.replace(stage, out)
        shutil.rmtree(previous, ignore_errors=True)
    except OSError as exc:
        raise HarnessError(f"Cannot write into {out}: {exc.strerror or exc}.") from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def write_run(result: Result, out: Path, stem: str, plot: bool = True, extra: dict | None = None) -> dict:
    """Write the run's files into ``out``, one set (a run's stem replaced as one: an earlier PNG of the stem
    goes when this run writes none); the summary, as written to the JSON file (with ``extra``'s keys)."""
    from harness.plotting import plot_result

    try:
        with output_set(out, tuple(f"{glob.escape(stem)}.{kind}" for kind in ("csv", "json", "png"))):
            csv_path = out / f"{stem}.csv"
            with whole(csv_path) as temporary:
                result.data.to_csv(temporary, index=False, float_format=CSV_FLOAT_FORMAT)
            summary = {"status": result.status, "csv": str(csv_path), **result.summary(), **(extra or {})}
            if plot:
                summary["png"] = str(plot_result(result, out / f"{stem}.png"))
            summary_path = out / f"{stem}.json"
            summary["json"] = str(summary_path)
            with whole(summary_path) as temporary:
                temporary.write_text(json.dumps(json_safe(summary), indent=2) + "\n")
    except OSError as exc:
        raise HarnessError(f"Cannot write the run's files into {out}: {exc.strerror or exc}.") from None
    return summary
