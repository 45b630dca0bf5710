"""Outputs: what one run writes (the contract of ``b747-harness run``): DIR/STEM.csv, the time histories
(``time_s``, every State field, the command signals); DIR/STEM.png, the main signals; DIR/STEM.json, the summary
(status, stop, envelope, metrics, metadata and the paths written). And how every command writes: its output
folder checked before any work (``check_out_folder``), each file whole or absent (``whole``: written under a
temporary name beside it and renamed into place, so a failure or a signal leaves the previous file or none), a
report's whole folder staged and moved into place at the end (``staged_folder``)."""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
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


@contextlib.contextmanager
def whole(path):
    """Yield a temporary path beside ``path`` (same suffix, so writers that go by it still do) to write the file
    to; renamed into place when the block ends without error, removed otherwise. An OSError says which file."""
    path = Path(path)
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix or ".tmp", dir=path.parent)
    except OSError as exc:
        raise HarnessError(f"Cannot write {path}: {exc.strerror or exc}.") from None
    os.close(handle)
    try:
        yield Path(temporary)
        os.replace(temporary, path)
    except OSError as exc:
        raise HarnessError(f"Cannot write {path}: {exc.strerror or exc}.") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)


@contextlib.contextmanager
def staged_folder(out):
    """Yield an empty folder beside ``out`` to write a whole set of files into; when the block ends without error
    it takes ``out``'s place (the previous ``out`` removed), otherwise it is removed and ``out`` is as it was."""
    out = Path(out)
    out.absolute().parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.absolute().parent))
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
    """Write the run's files into ``out``; the summary, as written to the JSON file (with ``extra``'s keys)."""
    from harness.plotting import plot_result

    try:
        out.mkdir(parents=True, exist_ok=True)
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
