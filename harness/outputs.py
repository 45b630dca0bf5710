"""What one run writes (the contract of ``b747-harness run``): DIR/STEM.csv, the time histories (``time_s``,
every State field, the command signals); DIR/STEM.png, the main signals; DIR/STEM.json, the summary
(status, stop, envelope, metrics, metadata and the paths written)."""

from __future__ import annotations

import json
import math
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


def write_run(result: Result, out: Path, stem: str, plot: bool = True) -> dict:
    """Write the run's files into ``out``; the summary, as written to the JSON file."""
    from harness.plotting import plot_result

    try:
        out.mkdir(parents=True, exist_ok=True)
        csv_path = out / f"{stem}.csv"
        result.data.to_csv(csv_path, index=False)
        summary = {"status": result.status, "csv": str(csv_path), **result.summary()}
        if plot:
            summary["png"] = str(plot_result(result, out / f"{stem}.png"))
        summary_path = out / f"{stem}.json"
        summary["json"] = str(summary_path)
        summary_path.write_text(json.dumps(json_safe(summary), indent=2) + "\n")
    except OSError as exc:
        raise HarnessError(f"Cannot write the run's files into {out}: {exc.strerror or exc}.") from None
    return summary
