"""The assessment: campaigns graded by the criteria, figures, and the report (index.html, report.md).

``assess`` runs the named campaigns (all by default) on one backend, grades every step response
(Table 7.2, the civil requirements, and a low-order equivalent system's short-period level), draws one
figure per campaign in the thesis's layout, and writes the report, the metric tables as CSV and
``thesis_vs_ours.csv``. On the JSBSim backend the native plant runs the same series and the report lists
where the two disagree.
"""

from __future__ import annotations

import base64
import html
import math
import re
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from harness import criteria
from harness.atmosphere import gravity_fps2
from harness.campaigns import (
    APPENDIX_C_POINTS,
    CAMPAIGNS,
    FOUR_POINTS,
    CampaignRuns,
    graded_window_s,
    metrics_table,
    points_of,
    run_campaigns,
)
from harness.runner import result_metrics
from harness.flight_points import reference_condition
from harness.aircraft_data import default_schedule
from harness.scenarios import scenario_by_name

DEG = math.pi / 180.0
# points flown in the terminal flight phase (MIL-F-8785C Category C); all others are Category B
CATEGORY_C_POINTS = ("approach", "FC1", "FC2")
DISAGREEMENT = {"rise_time_s": 0.1, "settling_time_5pct_s": 0.2, "overshoot_pct": 1.0, "steady_state_error_pct": 1.0}


def flight_phase_category(point_name: str) -> str:
    return "C" if point_name in CATEGORY_C_POINTS else "B"


def n_alpha_at(point) -> float:
    ref = reference_condition(point)
    derivatives = default_schedule().lookup_named(point.mach, point.altitude_ft)
    return criteria.n_alpha_g_rad(derivatives["Zw"], derivatives["Zwdot"], ref.u_fps,
                                  float(gravity_fps2(point.altitude_ft)))


def _verdict_columns(prefix: str, verdict: criteria.Verdict) -> dict:
    return {**{f"{prefix}_{k}": v for k, v in verdict.items.items()}, f"{prefix}_pass": verdict.passed,
            f"{prefix}_reason": verdict.reason}


def grade(names, runs: CampaignRuns) -> pd.DataFrame:
    """The metrics table with the verdicts: Table 7.2 (``t72_*``, against the steady state), the
    steady-state error against the demand (``sse_*``), the civil requirements (``civil_*``), each with the
    reason it failed, the LOES short-period level, the dropback of a pulse, and, for step runs graded over
    a shorter window than the run, the same verdicts over the whole run (``long_*``)."""
    table = metrics_table(names, runs)
    extra = []
    for name in names:
        campaign = CAMPAIGNS[name]
        for series in campaign.series:
            scenario = scenario_by_name(series.scenario)
            tracking = scenario.tracking
            for point_name, point, result in zip(series.points, points_of(series.points), runs.results[series.key()]):
                duration = result.metadata["duration_s"]
                window = graded_window_s(campaign, scenario, duration)
                m = result_metrics(result.data, scenario, duration, window)
                row = {**_verdict_columns("t72", criteria.table_7_2(m)),
                       **_verdict_columns("sse", criteria.steady_state_error(m))}
                d = result.data
                inside = (d["time_s"] >= window[0]) & (d["time_s"] <= window[1])
                amplitude = scenario.amplitude_rad()
                if inside.sum() >= 3:
                    civil = criteria.civil_requirements(
                        d["time_s"][inside].to_numpy(), d[tracking.signal][inside].to_numpy(), amplitude,
                        point.altitude_ft, m["rise_time_s"], m["overshoot_pct"],
                        m["control_activity_pct"] if series.turbulence else None)
                else:
                    civil = criteria.Verdict({"rise_time": False}, ("the run stopped before the step",))
                row.update(_verdict_columns("civil", civil))
                full_run = scenario.metric_window_s(duration)
                if scenario.shape == "step" and window != full_run:
                    long = result_metrics(d, scenario, duration, full_run)
                    row.update(long_window_s=full_run[1] - full_run[0], long_settled=long["settled"],
                               long_steady_state_error_pct=long["steady_state_error_pct"],
                               long_t72_pass=criteria.table_7_2(long).passed,
                               long_sse_pass=criteria.steady_state_error(long).passed)
                if inside.sum() >= 3:
                    row.update(_equivalent_system(series, point, point_name, d, inside, amplitude, tracking.signal))
                if series.scenario == "q-pulse" and result.status == "ok":
                    row.update(criteria.dropback(d["time_s"].to_numpy(), d["q_rad_s"].to_numpy(),
                                                 d["theta_pert_rad"].to_numpy(), window[1]))
                extra.append(row)
    return pd.concat([table, pd.DataFrame(extra)], axis=1)


def _equivalent_system(series, point, point_name, data, inside, amplitude, signal) -> dict:
    """The LOES grade of a q-step series (nothing for other scenarios or under turbulence)."""
    if series.scenario != "q-step" or series.turbulence:
        return {}
    return equivalent_system_grade(data["time_s"][inside].to_numpy(), data[signal][inside].to_numpy(), amplitude,
                                   point, point_name)


def equivalent_system_grade(time_s, q_rad_s, amplitude_rad_s: float, point, point_name: str) -> dict:
    """LOES fit of a pitch-rate step (from its start) and its MIL-F-8785C short-period level (and the level
    the thesis's Table 5.1 damping minima would give)."""
    y = (q_rad_s - q_rad_s[0]) / amplitude_rad_s
    if not np.all(np.isfinite(y)) or len(time_s) < 100:
        return {}
    fit = criteria.fit_equivalent_system(time_s, y)
    n_alpha = n_alpha_at(point)
    category = flight_phase_category(point_name)
    return {"loes_zeta": fit.zeta, "loes_omega_rad_s": fit.omega_rad_s, "loes_delay_s": fit.delay_s,
            "loes_cap_1_s2": fit.cap(n_alpha), "loes_rms": fit.rms_error, "category": category,
            "short_period_level": criteria.short_period_level(fit.zeta, fit.omega_rad_s, n_alpha, category),
            "short_period_level_thesis_table_5_1": criteria.short_period_level(
                fit.zeta, fit.omega_rad_s, n_alpha, category, "thesis-table-5.1")}


# -- figures -------------------------------------------------------------------------------------------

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


def open_loop_levels(point_names=FOUR_POINTS) -> pd.DataFrame:
    """MIL-F-8785C levels of the bare aircraft's modes at the points (linearised native plant)."""
    from harness.flight_points import point_by_name
    from harness.linear import lateral_modes, linearise, longitudinal_modes

    rows = []
    for name in point_names:
        point = point_by_name(name)
        longitudinal, lateral = linearise(point)
        lon, lat = longitudinal_modes(longitudinal), lateral_modes(lateral)
        category = flight_phase_category(name)
        sp = lon["short_period"]
        n_alpha = n_alpha_at(point)
        rows.append({
            "point": name, "category": category,
            "short_period_zeta": sp["zeta"], "short_period_omega_rad_s": sp["omega_rad_s"],
            "cap_1_s2": sp["omega_rad_s"] ** 2 / n_alpha,
            "short_period_level": criteria.short_period_level(sp["zeta"], sp["omega_rad_s"], n_alpha, category),
            "phugoid_level": criteria.phugoid_level(lon["phugoid"]["zeta"], lon["phugoid"]["omega_rad_s"]),
            "dutch_roll_level": criteria.dutch_roll_level(lat["dutch_roll"]["zeta"], lat["dutch_roll"]["omega_rad_s"],
                                                          category),
            "roll_mode_level": criteria.roll_mode_level(-1.0 / lat["roll"]["eigenvalue_1_s"]),
            "spiral_level": criteria.spiral_level(lat["spiral"]["eigenvalue_1_s"], category),
            "short_period_level_thesis_table_5_1": criteria.short_period_level(
                sp["zeta"], sp["omega_rad_s"], n_alpha, category, "thesis-table-5.1"),
        })
    return pd.DataFrame(rows)


def window_dependent_verdicts(graded: pd.DataFrame) -> pd.DataFrame:
    """Step runs whose Table 7.2 or steady-state-error verdict differs between the graded window and the
    whole run."""
    if "long_t72_pass" not in graded:
        return pd.DataFrame()
    rows = graded[graded["long_t72_pass"].notna()]
    differ = rows[(rows["t72_pass"] != rows["long_t72_pass"].astype(bool))
                  | (rows["sse_pass"] != rows["long_sse_pass"].astype(bool))]
    return differ[["campaign", "series", "point", "window_s", "t72_pass", "sse_pass", "steady_state_error_pct",
                   "long_window_s", "long_t72_pass", "long_sse_pass", "long_steady_state_error_pct"]]


def table_5_1_changes(graded: pd.DataFrame, bare: pd.DataFrame) -> pd.DataFrame:
    """Every short-period grade that the thesis's Table 5.1 damping minima would change."""
    rows = []
    if "short_period_level_thesis_table_5_1" in graded:
        loes = graded[graded["short_period_level"].notna()]
        changed = loes[loes["short_period_level"] != loes["short_period_level_thesis_table_5_1"]]
        for _, row in changed.iterrows():
            rows.append({"source": f"{row['campaign']}: {row['series']}", "point": row["point"],
                         "category": row["category"], "zeta": row["loes_zeta"],
                         "level_mil_f_8785c": int(row["short_period_level"]),
                         "level_thesis_table_5_1": int(row["short_period_level_thesis_table_5_1"])})
    for _, row in bare[bare["short_period_level"] != bare["short_period_level_thesis_table_5_1"]].iterrows():
        rows.append({"source": "bare aircraft", "point": row["point"], "category": row["category"],
                     "zeta": row["short_period_zeta"], "level_mil_f_8785c": int(row["short_period_level"]),
                     "level_thesis_table_5_1": int(row["short_period_level_thesis_table_5_1"])})
    return pd.DataFrame(rows, columns=["source", "point", "category", "zeta", "level_mil_f_8785c",
                                       "level_thesis_table_5_1"])


def plant_description(runs: CampaignRuns) -> str:
    """Which plant and equations produced the runs, read from the runs' own metadata."""
    variants = sorted({r.metadata["backend"].get("equations", "-") for results in runs.results.values()
                       for r in results})
    names = sorted({r.metadata["backend"]["name"] for results in runs.results.values() for r in results})
    if names == ["jsbsim"]:
        return "JSBSim (gravity and Euler kinematics resolved exactly, as the native 'full' equations)"
    text = {"full": "the full equations (exact gravity and Euler kinematics; CR-2144's modes)",
            "thesis": "the thesis's (6.21)-(6.22) as printed (small-angle gravity and kinematics)"}
    return "native plant on " + " and ".join(text.get(v, v) for v in variants)


def definitions_text(plant: str) -> list[str]:
    """The paragraphs saying how every verdict of the report is defined."""
    return [
        f"Plant: {plant}. Points: Table 7.3's climb (M 0.76, 25,000 ft), cruise (M 0.85, 36,000 ft), descent "
        "(M 0.5, 20,000 ft) and approach (M 0.25, 8,000 ft); `cruise-ch8` is chapter 8's cruise, M 0.85 at "
        "40,000 ft (thesis 8.2.2-8.2.3), where the chapter-8 laws are designed and their cruise campaigns fly; "
        "FC5-FC10 are CR-2144's conditions.",
        "Table 7.2 (`t72_pass`): delay <= 2.6 s, 10-90 % rise <= 5 s, peak time <= 5.3 s, 5 % settling <= 16.7 s, "
        "overshoot <= 37 %, each against the response's own steady-state value as the table defines them "
        "(python-control's step_info convention: the final value is the last sample of the window). A "
        "response has a steady state when it stays within 5 % of its final value over the last quarter of the "
        "window; without one, or with any item undefined, it fails (`t72_reason`). The tracking metrics "
        "(`rise_time_s`, `overshoot_pct`, `steady_state_error_pct`, ...) are against the demand.",
        f"Steady-state error (`sse_pass`): |error| against the demand <= {criteria.STEADY_STATE_ERROR_LIMIT_PCT:g} "
        "% in a window where the response has a steady state (thesis 9.5, 9.6.1). Civil (`civil_pass`, thesis "
        "7.5): against the demand, rise < 5 s, 1 % settling < 20 s, overshoot < 5 % above 305 m (30 % below), "
        "mean elevator rate < 33 % of the maximum under moderate turbulence; a response that never rises or "
        "never settles fails.",
        "Windows: each campaign's graded window is in the table below (`window_s`, seconds after the step; a "
        "pulse is graded over its 5 s plateau and its return is the dropback). Step runs last 30 s and are also "
        "graded over the whole run (`long_*`); the verdicts that differ between the two windows are tabled.",
        "Short-period level: a low-order equivalent system fitted to the first 10 s of each q-step, graded by "
        "MIL-F-8785C Class III damping (Table IV) and CAP (Figures 1-3) with n/alpha = -Zw U0 / ((1 - Zwdot) g); "
        "Category C at approach and FC1-FC2, B elsewhere. The thesis's Table 5.1 prints other damping minima "
        "(Category C 0.5 / 0.35 / 0.25); the grades they would change are tabled.",
    ]


def _section(md: list, body: list, title: str, paragraphs: list[str], frame: pd.DataFrame | None = None,
             index: bool = False, empty: str = "None.") -> None:
    """One report section, in both the Markdown and the HTML."""
    md += [f"## {title}", "", *[f"{p}\n" for p in paragraphs]]
    body += [f"<h2>{html.escape(title)}</h2>", *[f"<p>{html.escape(p)}</p>" for p in paragraphs]]
    if frame is not None:
        md += [markdown_table(frame, index=index) if len(frame) else empty, ""]
        body += [frame.to_html(index=index, float_format="%.3g") if len(frame) else f"<p>{empty}</p>"]


# -- the report --------------------------------------------------------------------------------------

def levels_map(graded: pd.DataFrame) -> pd.DataFrame:
    """Short-period level (1-4) per controller (its thesis defaults) and flight point."""
    picked = graded[graded["campaign"].isin(["best-of-each", "smc-four-points", "do-smc-p-term", "ndi-design-points",
                                             "appendix-c"])]
    picked = picked[picked["series"].str.contains("designed at cruise") | (picked["campaign"] != "ndi-design-points")]
    if "short_period_level" not in picked:
        return pd.DataFrame()
    table = picked.pivot_table(index="controller", columns="point", values="short_period_level", aggfunc="first")
    order = [p for p in (*FOUR_POINTS, *APPENDIX_C_POINTS) if p in table.columns]
    return table[order]


def disagreements(graded: pd.DataFrame, native: pd.DataFrame) -> pd.DataFrame:
    """Series and points where the JSBSim and native metrics differ by more than DISAGREEMENT."""
    keys = ["campaign", "series", "point"]
    merged = graded.merge(native, on=keys, suffixes=("_jsbsim", "_native"))
    rows = []
    for _, row in merged.iterrows():
        if row["status_jsbsim"] != row["status_native"]:
            rows.append({**{k: row[k] for k in keys}, "metric": "status", "jsbsim": row["status_jsbsim"],
                         "native": row["status_native"]})
        for metric, limit in DISAGREEMENT.items():
            a, b = row[f"{metric}_jsbsim"], row[f"{metric}_native"]
            if (a is None) != (b is None) or (a is not None and b is not None and abs(a - b) > limit):
                rows.append({**{k: row[k] for k in keys}, "metric": metric, "jsbsim": a, "native": b})
    return pd.DataFrame(rows, columns=[*keys, "metric", "jsbsim", "native"])


def file_stem(name: str) -> str:
    """A campaign name as a file name that works on every system: an outside controller's campaign
    ('outside:path/to/file.py:Class') keeps only letters, digits, '.', '_' and '-'."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "campaign"


def markdown_table(frame: pd.DataFrame, index: bool = False) -> str:
    """A GitHub-style Markdown table (pandas' to_markdown needs an extra package)."""
    frame = frame.reset_index() if index else frame

    def cell(value) -> str:
        if isinstance(value, float):
            return "-" if math.isnan(value) else f"{value:.4g}"
        return "-" if value is None else str(value).replace("|", "/")

    header = "| " + " | ".join(str(c) for c in frame.columns) + " |"
    rule = "|" + "---|" * len(frame.columns)
    rows = ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *rows])


def _image_tag(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}" style="max-width:100%">'


def write_report(out: Path, backend_name: str, names, graded: pd.DataFrame, runs: CampaignRuns,
                 claims: pd.DataFrame, disagreement: pd.DataFrame | None) -> dict[str, Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = {"metrics": out / "metrics.csv", "claims": out / "thesis_vs_ours.csv", "levels": out / "levels.csv"}
    graded.to_csv(files["metrics"], index=False)
    claims.to_csv(files["claims"], index=False)
    levels = levels_map(graded)
    levels.to_csv(files["levels"])
    bare = open_loop_levels()
    files["open_loop_levels"] = out / "open_loop_levels.csv"
    bare.to_csv(files["open_loop_levels"], index=False)
    if disagreement is not None:
        files["disagreements"] = out / "disagreements.csv"
        disagreement.to_csv(files["disagreements"], index=False)
    figures = {}
    for name in names:
        campaign = CAMPAIGNS[name]
        stem = file_stem(name)
        figures[name] = [campaign_figure(name, runs, out / f"{stem}.png")]
        if campaign.extra_signal:
            figures[name].append(campaign_figure(name, runs, out / f"{stem}_{campaign.extra_signal}.png",
                                                 campaign.extra_signal, campaign.extra_truth))
        if name == "best-of-each":
            figures[name].append(cstar_figure(runs, name, out / f"{stem}_cstar.png"))
    summary = summary_table(graded)
    shown = ["series", "point", "status", "window_s", "rise_time_s", "settling_time_5pct_s", "overshoot_pct",
             "steady_state_error_pct", "control_activity_pct", "final_value_ratio", "t72_pass", "t72_reason",
             "sse_pass", "civil_pass", "long_steady_state_error_pct", "long_t72_pass", "short_period_level",
             "q_m_over_q_s", "db_over_q_s_s"]
    plant = plant_description(runs)
    windows = pd.DataFrame([{"campaign": n, "figures": CAMPAIGNS[n].figures,
                             "window_s": "plateau (5 s)" if CAMPAIGNS[n].series[0].scenario.endswith("pulse")
                             else ("whole run" if CAMPAIGNS[n].window_s is None else f"{CAMPAIGNS[n].window_s:g}"),
                             "source": CAMPAIGNS[n].window_source} for n in names])
    md = [f"# B747 flight-control assessment ({backend_name} backend)", "",
          "Metrics of every graded response, Table 7.2 verdicts (`t72_pass`), civil requirements and the "
          "short-period level of a fitted low-order equivalent system (MIL-F-8785C Class III).", "",
          "## Summary", "", markdown_table(summary), "",
          "## Short-period level (1-4) per controller and point", "",
          "From a low-order equivalent system fitted to each q-step (damping and CAP, MIL-F-8785C Class III; "
          "Category C at approach, B elsewhere; 4 = worse than Level 3).", "", markdown_table(levels, index=True), "",
          "## The bare aircraft's levels (MIL-F-8785C Class III)", "", markdown_table(bare), "",
          "Dropback (`q_m_over_q_s`, `db_over_q_s_s`, from the pulse runs) and C* are computed, not graded: "
          "no boundary with a primary source was found (harness/criteria.py).", "",
          "## The thesis's claims against ours", "", markdown_table(claims), ""]
    body = [f"<h1>B747 flight-control assessment ({html.escape(backend_name)} backend)</h1>",
            "<h2>Summary</h2>", summary.to_html(index=False),
            "<h2>Short-period level (1-4) per controller and point</h2>",
            "<p>From a low-order equivalent system fitted to each q-step (damping and CAP, MIL-F-8785C Class III; "
            "Category C at approach, B elsewhere; 4 = worse than Level 3).</p>", levels.to_html(),
            "<h2>The bare aircraft's levels (MIL-F-8785C Class III)</h2>", bare.to_html(index=False),
            "<p>Dropback and C* are computed, not graded: no boundary with a primary source was found.</p>",
            "<h2>The thesis's claims against ours</h2>", claims.to_html(index=False)]
    _section(md, body, "How the verdicts are defined", definitions_text(plant), windows)
    _section(md, body, "Verdicts that depend on the window",
             ["Step runs whose Table 7.2 or steady-state-error verdict over the campaign's window differs from "
              "the one over the whole 30 s run. The thesis's claims refer to its figures, whose window it does "
              "not state except for Fig. 9.5 (30 s); its 9.6.1 steady-state errors match the 10 s window."],
             window_dependent_verdicts(graded), empty="No verdict depends on the window.")
    _section(md, body, "Grades the thesis's Table 5.1 would change",
             ["Short-period levels under MIL-F-8785C Table IV (graded) and under the thesis's Table 5.1 minima."],
             table_5_1_changes(graded, bare), empty="No grade would change.")
    if disagreement is not None:
        md += ["## Where JSBSim and the native plant disagree", "",
               markdown_table(disagreement) if len(disagreement) else "Nowhere beyond the limits.", ""]
        body += ["<h2>Where JSBSim and the native plant disagree</h2>",
                 disagreement.to_html(index=False) if len(disagreement) else "<p>Nowhere beyond the limits.</p>"]
    for name in names:
        campaign = CAMPAIGNS[name]
        rows = graded[graded["campaign"] == name]
        columns = [c for c in shown if c in rows.columns]
        md += [f"## {campaign.title}", "", f"Thesis Fig. {campaign.figures}.", "",
               *[f"![{name}]({p.name})" for p in figures[name]], "", markdown_table(rows[columns]), ""]
        body += [f"<h2>{html.escape(campaign.title)}</h2>", f"<p>Thesis Fig. {html.escape(campaign.figures)}.</p>",
                 *[_image_tag(p) for p in figures[name]], rows[columns].to_html(index=False, float_format="%.3g")]
    files["report_md"] = out / "report.md"
    files["report_md"].write_text("\n".join(md))
    files["index"] = out / "index.html"
    files["index"].write_text("<!DOCTYPE html><html><head><meta charset='utf-8'><title>B747 assessment</title>"
                              "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;"
                              "font-size:80%}td,th{border:1px solid #ccc;padding:2px 6px}</style></head><body>"
                              + "\n".join(body) + "</body></html>")
    return files


def summary_table(graded: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for name, group in graded.groupby("campaign", sort=False):
        rows.append({"campaign": name, "figures": CAMPAIGNS[name].figures, "runs": len(group),
                     "ok": int((group["status"] == "ok").sum()),
                     "table_7_2_pass": int(group["t72_pass"].sum()),
                     "steady_state_error_pass": int(group["sse_pass"].sum()),
                     "civil_pass": int(group["civil_pass"].sum()),
                     "median_rise_s": group["rise_time_s"].median(),
                     "median_overshoot_pct": group["overshoot_pct"].median()})
    return pd.DataFrame(rows)


def assess(names, make_backend: Callable, backend_name: str, out: Path, seed: int = 0,
           progress: Callable | None = None, native_backend: Callable | None = None) -> dict:
    """Run, grade and report. Returns the written files and the tables."""
    from harness.claims import thesis_claims

    runs = run_campaigns(names, make_backend, seed, progress)
    graded = grade(names, runs)
    disagreement = None
    if native_backend is not None:
        native_runs = run_campaigns(names, native_backend, seed, progress)
        disagreement = disagreements(graded, grade(names, native_runs))
    claims = thesis_claims(graded, runs)
    files = write_report(out, backend_name, names, graded, runs, claims, disagreement)
    return {"files": files, "graded": graded, "claims": claims, "summary": summary_table(graded)}
