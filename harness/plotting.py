"""A PNG of one run's main signals: rates against commands, attitude, air data, surfaces."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.results import Result


def _pyplot():
    """pyplot on the file-only Agg backend (machines with no screen), chosen when a figure is drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt

_DEG = 180.0 / np.pi


def plot_result(result: Result, path: Path) -> Path:
    data = result.data
    t = data["time_s"]
    meta = result.metadata
    plt = _pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(11, 8.5), sharex=True)
    panels = [
        ("body rates (deg/s)", [("p_rad_s", "p_cmd_rad_s"), ("q_rad_s", "q_cmd_rad_s"), ("r_rad_s", "r_cmd_rad_s")]),
        ("surfaces (deg)", [("elevator_rad", "elevator_cmd_rad"), ("aileron_rad", "aileron_cmd_rad"),
                            ("rudder_rad", "rudder_cmd_rad")]),
        ("attitude (deg)", [("theta_pert_rad", None), ("phi_rad", None), ("psi_rad", None)]),
        ("air-flow angles (deg)", [("alpha_rad", None), ("beta_rad", None)]),
    ]
    for ax, (title, signals) in zip(axes.flat, panels):
        for signal, command in signals:
            (line,) = ax.plot(t, data[signal] * _DEG, label=signal.rsplit("_rad", 1)[0])
            if command is not None and np.any(data[command] != 0):
                ax.plot(t, data[command] * _DEG, "--", color=line.get_color(), label=f"{command.rsplit('_rad', 1)[0]}")
        ax.set_title(title)
        ax.legend(fontsize="small", loc="best")
        ax.grid(True, alpha=0.3)
    ax_mach = axes[2, 0]
    ax_mach.plot(t, data["mach"], label="Mach")
    ax_mach.set_title("Mach")
    ax_mach.grid(True, alpha=0.3)
    ax_alt = axes[2, 1]
    ax_alt.plot(t, data["altitude_ft"], label="altitude")
    ax_alt.set_title("altitude (ft)")
    ax_alt.grid(True, alpha=0.3)
    for ax in axes.flat:
        ax.ticklabel_format(axis="y", useOffset=False)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    point = meta["point"]
    fig.suptitle(
        f"{meta['scenario']['name']} - controller {meta['controller']['name']} - "
        f"{point['name'] or 'point'} (M {point['mach']:g}, {point['altitude_ft']:g} ft) - "
        f"{meta['backend']['name']} - status {result.status}"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_comparison(native: Result, jsbsim: Result, case: dict, path: Path) -> Path:
    """One panel per compared signal: native solid, JSBSim dashed, and their difference (right axis)."""
    from harness.jsbsim.crosscheck import SURFACE_SIGNALS, aligned

    signals = list(case["signals"])
    columns = 4
    rows = -(-len(signals) // columns)
    plt = _pyplot()
    fig, axes = plt.subplots(rows, columns, figsize=(4 * columns, 2.6 * rows), sharex=True)
    t = native.data["time_s"].to_numpy()
    for ax, name in zip(axes.flat, signals):
        x_native, x_jsbsim = aligned(native.data[name].to_numpy(), jsbsim.data[name].to_numpy(),
                                     name not in SURFACE_SIGNALS)
        times = t[: len(x_native)]
        ax.plot(times, x_native, label="native")
        ax.plot(times, x_jsbsim, "--", label="JSBSim")
        twin = ax.twinx()
        twin.plot(times, x_jsbsim - x_native, color="tab:red", linewidth=0.8)
        twin.tick_params(axis="y", colors="tab:red", labelsize="x-small")
        verdict = case["signals"][name]
        ax.set_title(f"{name}: {verdict['pct_diff']:.2f}% (tol {verdict['tolerance_pct']:g}%)"
                     f"{'' if verdict['pass'] else ' FAIL'}", fontsize="small")
        ax.tick_params(labelsize="x-small")
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(signals):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize="x-small")
    fig.suptitle(f"{case['scenario']} at {case['point']}: change from the initial value; red: JSBSim - native")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
