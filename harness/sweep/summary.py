"""Summaries of a sweep's results: a table per controller and Mach x altitude envelope maps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

MAP_METRICS = ("overshoot_pct", "settling_time_5pct_s", "steady_state_error_pct", "short_period_level")


def summary_table(results: pd.DataFrame) -> pd.DataFrame:
    """Per backend, controller and parameters: cases, failures, and the median of each metric."""
    group = results.groupby(["backend", "controller", "params", "scenario"], sort=False)
    table = group.agg(cases=("key", "size"), ok=("status", lambda s: int((s == "ok").sum())),
                      failed=("status", lambda s: int((s == "failed").sum())),
                      diverged=("status", lambda s: int((s == "diverged").sum())),
                      median_rise_s=("rise_time_s", "median"), median_overshoot_pct=("overshoot_pct", "median"),
                      median_settling_5pct_s=("settling_time_5pct_s", "median"),
                      median_sse_pct=("steady_state_error_pct", "median"))
    return table.reset_index()


def envelope_maps(results: pd.DataFrame, out: Path) -> list[Path]:
    """Mach x altitude heat maps (median over samples) of each map metric, per controller: PNG and CSV."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    from harness.flight_points import named_points

    grid = results[~results["point"].isin(named_points())]  # the [points] Mach x altitude grid
    if grid.empty:
        return written
    for (controller, params), rows in grid.groupby(["controller", "params"], sort=False):
        label = f"{controller}{'' if params == '{}' else ' ' + params}"
        stem = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in label)[:80]
        metrics = [m for m in MAP_METRICS if m in rows and rows[m].notna().any()]
        if not metrics:
            continue
        fig, axes = plt.subplots(1, len(metrics), figsize=(4.5 * len(metrics), 3.6), squeeze=False)
        for ax, metric in zip(axes[0], metrics):
            table = rows.pivot_table(index="altitude_ft", columns="mach", values=metric, aggfunc="median")
            table.to_csv(out / f"map_{stem}_{metric}.csv")
            image = ax.imshow(table.to_numpy(dtype=float), origin="lower", aspect="auto",
                              extent=[-0.5, len(table.columns) - 0.5, -0.5, len(table.index) - 0.5])
            ax.set_xticks(range(len(table.columns)), [f"{m:g}" for m in table.columns])
            ax.set_yticks(range(len(table.index)), [f"{h:,.0f}" for h in table.index])
            ax.set_xlabel("Mach")
            ax.set_ylabel("altitude (ft)")
            ax.set_title(metric, fontsize="small")
            fig.colorbar(image, ax=ax)
            for (i, j), value in np.ndenumerate(table.to_numpy(dtype=float)):
                if np.isfinite(value):
                    ax.text(j, i, f"{value:.3g}", ha="center", va="center", fontsize="x-small", color="w")
        fig.suptitle(label)
        fig.tight_layout()
        path = out / f"map_{stem}.png"
        fig.savefig(path, dpi=80)
        plt.close(fig)
        written.append(path)
    return written
