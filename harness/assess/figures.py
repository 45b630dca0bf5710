"""Figures of the assessment: one per campaign in the thesis's layout, and C* time histories."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from harness.assess import criteria
from harness.assess.campaigns import CAMPAIGNS, CampaignRuns
from harness.plant.atmosphere import gravity_fps2
from harness.scenarios import scenario_by_name

DEG = math.pi / 180.0


def campaign_figure(name: str, runs: CampaignRuns, path: Path, signal_column: str | None = None,
                    truth_column: str | None = None) -> Path:
    """One panel per flight point: every series' graded signal (or ``signal_column``), the command
    dashed, the Table 7.2 overshoot limit and the 5 % band of step commands drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    campaign = CAMPAIGNS[name]
    points = list(dict.fromkeys(p for s in campaign.series for p in s.points))
    columns = min(len(points), 2) if len(points) <= 4 else 3
    rows = -(-len(points) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(6.5 * columns, 3.6 * rows), squeeze=False)
    for ax, point_name in zip(axes.flat, points):
        for series in campaign.series:
            if point_name not in series.points:
                continue
            result = runs.results[series.key()][series.points.index(point_name)]
            d = result.data
            tracking = scenario_by_name(series.scenario).tracking
            column = signal_column or tracking.signal
            scale = 1 / DEG if column.endswith("_rad_s") else 1.0
            (line,) = ax.plot(d["time_s"], d[column] * scale, label=series.label, linewidth=1.2)
            if truth_column:
                ax.plot(d["time_s"], d[truth_column] * scale, ":", color=line.get_color(), label=f"{series.label} (true)")
        first = campaign.series[0]
        d = runs.results[first.key()][first.points.index(point_name) if point_name in first.points else 0].data
        if signal_column is None:
            command = scenario_by_name(first.scenario).tracking.command
            ax.plot(d["time_s"], d[command] / DEG, "k--", linewidth=1.0, label="command")
            if first.scenario.endswith("step"):
                amplitude = scenario_by_name(first.scenario).amplitude_rad() / DEG
                ax.axhline(amplitude * (1 + criteria.TABLE_7_2_LIMITS["overshoot_ss_pct"] / 100), color="tab:red",
                           linestyle=":", linewidth=0.8, label="Table 7.2 overshoot (on the demand)")
                for band in (0.95, 1.05):
                    ax.axhline(amplitude * band, color="grey", linestyle=":", linewidth=0.6)
        ax.set_title(point_name)
        ax.set_xlabel("time (s)")
        label = signal_column or scenario_by_name(campaign.series[0].scenario).tracking.signal
        ax.set_ylabel(label.replace("_rad_s2", " (rad/s^2)").replace("_rad_s", " (deg/s)"))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small", ncol=2)
    for ax in list(axes.flat)[len(points):]:
        ax.set_visible(False)
    fig.suptitle(f"{campaign.title} (thesis Fig. {campaign.figures})")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def pilot_cstar(data: pd.DataFrame, pilot_station_ft: float = 86.0) -> np.ndarray:
    """C* (3.12) from a run: n_z at the pilot (CG load factor change plus x_p q-dot / g) and q."""
    g = float(gravity_fps2(data["altitude_ft"].iloc[0]))
    q_dot = np.gradient(data["q_rad_s"].to_numpy(), data["time_s"].to_numpy())
    nz_pilot = data["nz_g"].to_numpy() - data["nz_g"].iloc[0] + pilot_station_ft * q_dot / g
    return criteria.cstar(nz_pilot, data["q_rad_s"].to_numpy(), g_fps2=g)


def cstar_figure(runs: CampaignRuns, campaign_name: str, path: Path) -> Path:
    """C* time histories of a campaign's series (no envelope is graded: none with numbers was found)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    campaign = CAMPAIGNS[campaign_name]
    points = list(dict.fromkeys(p for s in campaign.series for p in s.points))
    fig, axes = plt.subplots(1, len(points), figsize=(4.2 * len(points), 3.4), squeeze=False)
    for ax, point_name in zip(axes[0], points):
        for series in campaign.series:
            if point_name in series.points:
                d = runs.results[series.key()][series.points.index(point_name)].data
                ax.plot(d["time_s"], pilot_cstar(d), label=series.label, linewidth=1.1)
        ax.set_title(point_name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("C* change (g)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small")
    fig.suptitle(f"C* = n_z,pilot + (400 / g) q for {campaign.title} (not graded: no sourced envelope)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
