"""The sweep's result store: one Parquet part per work unit, written atomically, read back on resume.

DIR/spec.toml is the spec the store belongs to; DIR/parts/<unit>.parquet holds one record per case
(key, the case's fields, status, stop reason, metrics), DIR/histories/<unit>.parquet the optional time
histories. A part is written to a temporary name and renamed, so a crash or Ctrl-C never leaves half a
part under its real name. On resume every part is read; an unreadable one is reported, removed, and its
cases are run again. DIR/results.parquet gathers all parts at the end (also atomically).
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from harness.errors import HarnessError


def _atomic_parquet(frame: pd.DataFrame, path: Path) -> None:
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(pa.Table.from_pandas(frame, preserve_index=False), temporary)
    os.replace(temporary, path)


class ResultStore:
    def __init__(self, directory: Path, spec_text: str):
        self.directory = Path(directory)
        self.parts = self.directory / "parts"
        self.histories = self.directory / "histories"
        spec_path = self.directory / "spec.toml"
        if spec_path.exists() and spec_path.read_text() != spec_text:
            raise HarnessError(f"{self.directory} holds the results of another sweep spec; give another --out.")
        self.parts.mkdir(parents=True, exist_ok=True)
        if not spec_path.exists():
            temporary = spec_path.with_name(".spec.toml.tmp")
            temporary.write_text(spec_text)
            os.replace(temporary, spec_path)

    def done_keys(self, report=print) -> set[str]:
        """Case keys already stored; an unreadable part is reported, removed and so recomputed."""
        keys: set[str] = set()
        for leftover in self.parts.glob(".*.tmp"):
            leftover.unlink()
        for part in sorted(self.parts.glob("*.parquet")):
            try:
                keys.update(pq.read_table(part, columns=["key"]).column("key").to_pylist())
            except (pa.ArrowInvalid, OSError) as exc:
                report(f"corrupt store file {part.name} ({str(exc).splitlines()[0]}): its cases are run again")
                part.unlink()
        return keys

    def write(self, unit_key: str, records: list[dict], histories: pd.DataFrame | None = None) -> None:
        if histories is not None and len(histories):
            self.histories.mkdir(exist_ok=True)
            _atomic_parquet(histories, self.histories / f"{unit_key}.parquet")
        _atomic_parquet(pd.DataFrame(records), self.parts / f"{unit_key}.parquet")

    def results(self) -> pd.DataFrame:
        parts = sorted(self.parts.glob("*.parquet"))
        if not parts:
            return pd.DataFrame()
        frame = pd.concat([pq.read_table(p).to_pandas() for p in parts], ignore_index=True)
        _atomic_parquet(frame, self.directory / "results.parquet")
        return frame
