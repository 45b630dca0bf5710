"""Summaries of a sweep's results: a table per controller, the worst case per controller and point, and
Mach x altitude envelope maps.

The statistics are over the cases that ran (status ok, diverged cases have no metrics): percentiles by
linear interpolation (numpy's default), the worst case the largest overshoot, |steady-state error| and
settling time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from harness.assess.figures import LEVEL_NAMES, level_colours
from harness.outputs import CSV_FLOAT_FORMAT, whole
from harness.plotting import save_figure

MAP_METRICS = ("overshoot_pct", "settling_time_5pct_s", "steady_state_error_pct", "short_period_level")
MAP_TITLES = {"overshoot_pct": "overshoot (%)", "settling_time_5pct_s": "5 % settling time (s)",
              "steady_state_error_pct": "steady-state error (%)", "short_period_level": "short-period level"}
SUMMARY_METRICS = {"rise": "rise_time_s", "overshoot": "overshoot_pct", "settling_5pct": "settling_time_5pct_s",
                   "sse": "steady_state_error_pct"}
GROUP = ["backend", "controller", "params", "scenario"]


def summary_table(results: pd.DataFrame) -> pd.DataFrame:
    """Per backend, controller and parameters: cases, how many ended each way (ok, failed, diverged, outside_model,
    nonfinite_command: they add up to cases), and the 5th, 50th and 95th percentile of each metric (``median_*`` is
    the 50th)."""
    results = results.assign(**{c: pd.to_numeric(results[c], errors="coerce") for c in SUMMARY_METRICS.values()
                                if c in results})  # a metric no case has is all None: object dtype
    group = results.groupby(GROUP, sort=False)
    table = group.agg(cases=("key", "size"), ok=("status", lambda s: int((s == "ok").sum())),
                      failed=("status", lambda s: int((s == "failed").sum())),
                      diverged=("status", lambda s: int((s == "diverged").sum())),
                      # the run's other ends (controller-error and timeout are a sweep's failed): every case counted once
                      outside_model=("status", lambda s: int((s == "outside-model").sum())),
                      nonfinite_command=("status", lambda s: int((s == "nonfinite-command").sum())),
                      median_rise_s=("rise_time_s", "median"), median_overshoot_pct=("overshoot_pct", "median"),
                      median_settling_5pct_s=("settling_time_5pct_s", "median"),
                      median_sse_pct=("steady_state_error_pct", "median"))
    for label, column in SUMMARY_METRICS.items():
        unit = column.rsplit("_", 1)[1]
        for q in (5, 95):
            table[f"p{q}_{label}_{unit}"] = group[column].quantile(q / 100)
    return table.reset_index()


def worst_cases(results: pd.DataFrame) -> pd.DataFrame:
    """Per backend, controller, parameters, scenario and point: the worst overshoot, |steady-state error| and
    settling time over its cases (uncertainty samples, turbulence), each with the key of the case."""
    rows = []
    results = results.assign(**{c: pd.to_numeric(results[c], errors="coerce") for c in SUMMARY_METRICS.values()
                                if c in results})
    for key, cases in results.groupby([*GROUP, "point"], sort=False):
        row = dict(zip([*GROUP, "point"], key), cases=len(cases), not_ok=int((cases["status"] != "ok").sum()))
        for label, column, value in (("overshoot_pct", "overshoot_pct", cases["overshoot_pct"]),
                                     ("abs_sse_pct", "steady_state_error_pct", cases["steady_state_error_pct"].abs()),
                                     ("settling_5pct_s", "settling_time_5pct_s", cases["settling_time_5pct_s"])):
            finite = value.dropna()
            row[f"worst_{label}"] = float(finite.max()) if len(finite) else None
            row[f"worst_{label}_case"] = cases.loc[finite.idxmax(), "key"] if len(finite) else None
        rows.append(row)
    return pd.DataFrame(rows)


def _readable_stem(controller: str, params: str) -> str:
    """A map's file name part: the controller and its parameters as name-value pairs (``do-smc-p_kp-1.5``),
    letters, digits, '.', '-' and '_' only."""
    import ast

    try:
        pairs = ast.literal_eval(params) if params else {}
    except (ValueError, SyntaxError):
        pairs = {}
    text = "_".join([controller.rsplit(":", 1)[-1], *(f"{k}-{v}" for k, v in sorted(pairs.items()))])
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in text)[:100]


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
        stem = _readable_stem(controller, params)
        metrics = [m for m in MAP_METRICS if m in rows and rows[m].notna().any()]
        if not metrics:
            continue
        fig, axes = plt.subplots(1, len(metrics), figsize=(4.5 * len(metrics), 3.6), squeeze=False)
        for ax, metric in zip(axes[0], metrics):
            discrete = metric == "short_period_level"
            statistic = "worst" if discrete else "median"  # a level's worst case; a figure's median over samples
            table = rows.pivot_table(index="altitude_ft", columns="mach", values=metric,
                                     aggfunc="max" if discrete else "median")
            with whole(out / f"map_{stem}_{metric}.csv") as temporary:
                table.to_csv(temporary, float_format=CSV_FLOAT_FORMAT)
            values = table.to_numpy(dtype=float)
            image = ax.imshow(values, origin="lower", aspect="auto",
                              extent=[-0.5, len(table.columns) - 0.5, -0.5, len(table.index) - 0.5],
                              **(level_colours() if discrete else {}))
            ax.set_xticks(range(len(table.columns)), [f"{m:g}" for m in table.columns])
            ax.set_yticks(range(len(table.index)), [f"{h:,.0f}" for h in table.index])
            ax.set_xlabel("Mach")
            ax.set_ylabel("altitude (ft)")
            ax.set_title(f"{MAP_TITLES[metric]}, {statistic} over the samples", fontsize="small")
            if discrete:
                bar = fig.colorbar(image, ax=ax, ticks=[1, 2, 3, 4])
                bar.ax.set_yticklabels(LEVEL_NAMES)
            else:
                fig.colorbar(image, ax=ax)
            middle = np.nanmean([np.nanmin(values), np.nanmax(values)]) if np.isfinite(values).any() else 0.0
            for (i, j), value in np.ndenumerate(values):
                if np.isfinite(value):  # dark text on the light half of the colour map
                    ax.text(j, i, f"{value:.3g}", ha="center", va="center", fontsize="x-small",
                            color="k" if discrete or value > middle else "w")
        fig.suptitle(label)
        fig.tight_layout()
        path = out / f"map_{stem}.png"
        save_figure(fig, path, dpi=150)
        written.append(path)
    return written
