"""The sweep's result store: one Parquet part per work unit, written atomically, checked on resume.

DIR/spec.toml is the spec the store belongs to; DIR/parts/<unit>.parquet holds one record per case
(key, the case's fields, status, stop reason, metrics), DIR/histories/<unit>.parquet the optional time
histories. Every file is written to a temporary name and renamed, with its SHA-256 beside it
(<file>.sha256), so a crash, Ctrl-C or a full disk never leaves half a file under its real name. On
resume every part and history is checked against its checksum (one without a checksum is read whole):
a file that fails is reported, removed, and its unit's cases are run again. DIR/results.parquet
gathers exactly the spec's cases, each once; stored cases that belong to no case of the spec (a part of
another sweep) are reported and left out.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from harness.errors import HarnessError


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _checksum_path(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def _atomic_parquet(frame: pd.DataFrame, path: Path) -> None:
    """Write ``path`` and its checksum, each under a temporary name first; on failure nothing is left."""
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    checksum = _checksum_path(path)
    temporary_checksum = checksum.with_name(f".{checksum.name}.{os.getpid()}.tmp")
    try:
        pq.write_table(pa.Table.from_pandas(frame, preserve_index=False), temporary)
        temporary_checksum.write_text(_sha256(temporary) + "\n")
        os.replace(temporary, path)
        os.replace(temporary_checksum, checksum)
    except OSError as exc:
        for leftover in (temporary, temporary_checksum):
            leftover.unlink(missing_ok=True)
        raise HarnessError(f"Cannot write {path}: {exc.strerror or exc}.") from None


def verify(path: Path) -> str | None:
    """Why ``path`` cannot be trusted, or None: its checksum differs, or (without one) it does not read whole."""
    checksum = _checksum_path(path)
    try:
        if checksum.exists():
            if checksum.read_text().strip() != _sha256(path):
                return "its checksum differs from the one recorded when it was written"
            return None
        pq.read_table(path)  # every column and page
    except (pa.ArrowInvalid, OSError, ValueError) as exc:
        return str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return None


class ResultStore:
    def __init__(self, directory: Path, spec_text: str):
        self.directory = Path(directory)
        self.parts = self.directory / "parts"
        self.histories = self.directory / "histories"
        spec_path = self.directory / "spec.toml"
        try:
            if spec_path.exists() and spec_path.read_text() != spec_text:
                raise HarnessError(f"{self.directory} holds the results of another sweep spec; give another --out.")
            self.parts.mkdir(parents=True, exist_ok=True)
            if not spec_path.exists():
                temporary = spec_path.with_name(".spec.toml.tmp")
                temporary.write_text(spec_text)
                os.replace(temporary, spec_path)
        except OSError as exc:
            raise HarnessError(f"Cannot use {self.directory} as the sweep's store: {exc.strerror or exc}; --out must "
                               "be a folder this user can write.") from None

    def _remove_unit(self, unit: str) -> None:
        for path in (self.parts / f"{unit}.parquet", self.histories / f"{unit}.parquet"):
            path.unlink(missing_ok=True)
            _checksum_path(path).unlink(missing_ok=True)

    def done_keys(self, expected: set[str], report=print) -> set[str]:
        """The spec's case keys already stored. A part or history that fails its check is reported and
        removed (its cases run again); stored cases outside ``expected`` are reported and ignored."""
        for folder in (self.parts, self.histories):
            for leftover in folder.glob(".*.tmp"):
                leftover.unlink()
        keys: set[str] = set()
        foreign = 0
        for part in sorted(self.parts.glob("*.parquet")):
            history = self.histories / part.name
            which, problem = part, verify(part)
            if problem is None and history.exists():
                which, problem = history, verify(history)
            if problem is not None:
                report(f"corrupt store file {which.name} in {which.parent.name}/ ({problem}): its cases are run again")
                self._remove_unit(part.stem)
                continue
            stored = set(pq.read_table(part, columns=["key"]).column("key").to_pylist())
            foreign += len(stored - expected)
            keys |= stored & expected
        if foreign:
            report(f"{foreign} stored case(s) belong to no case of this spec (parts of another sweep?): ignored")
        return keys

    def write(self, unit_key: str, records: list[dict], histories: pd.DataFrame | None = None) -> None:
        if histories is not None and len(histories):
            self.histories.mkdir(exist_ok=True)
            _atomic_parquet(histories, self.histories / f"{unit_key}.parquet")
        _atomic_parquet(pd.DataFrame(records), self.parts / f"{unit_key}.parquet")

    def results(self, expected: set[str]) -> pd.DataFrame:
        """Exactly the spec's cases that are stored, each once, gathered into DIR/results.parquet."""
        parts = sorted(self.parts.glob("*.parquet"))
        if not parts:
            return pd.DataFrame()
        frame = pd.concat([pq.read_table(p).to_pandas() for p in parts], ignore_index=True)
        frame = frame[frame["key"].isin(expected)].drop_duplicates("key").reset_index(drop=True)
        _atomic_parquet(frame, self.directory / "results.parquet")
        return frame
