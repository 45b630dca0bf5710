"""Every numeric claim the thesis's chapters 3 and 7-9 make about the assessed runs, beside our value.

Columns: claim, thesis_section, thesis_value, ours_value, unit, difference, reason, tolerance_rule. A claim
given as a bound ("within 2 %", "less than 0.05") has the bound as its value and ``difference`` says whether
ours keeps it; ``reason`` explains, in one line, a claim that ours does not match. A claim that holds over the
10 s window of the thesis's figures and not over the whole run says so (see harness.assess.campaigns on windows).

Tolerances: harness.assess.claim_table.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from harness.assess.campaigns import APPENDIX_C_POINTS, CAMPAIGNS, CHAPTER_8_CRUISE, FOUR_POINTS, STEP_WINDOW_S, CampaignRuns
from harness.assess.claim_analyses import analysis_claims, equation_variant_claims
from harness.assess.claim_table import (  # noqa: F401  printed_tolerance importable from here too
    ALMOST_NONE_PCT, ALMOST_NONE_RULE, COLUMNS, SMALL_ERROR_PCT, SMALL_ERROR_RULE, ClaimTable, printed_tolerance,
)
from harness.assess import criteria
from harness.assess.claims_audit import audited_claims
from harness.results import result_metrics
from harness.scenarios import scenario_by_name

def _row(graded: pd.DataFrame, campaign: str, series: str, point: str) -> pd.Series | None:
    rows = graded[(graded["campaign"] == campaign) & (graded["series"] == series) & (graded["point"] == point)]
    return None if rows.empty else rows.iloc[0]


def _metric(graded: pd.DataFrame, campaign: str, series: str, point: str, metric: str) -> float:
    row = _row(graded, campaign, series, point)
    if row is None or metric not in row or row[metric] is None or pd.isna(row[metric]):
        return float("nan")
    return float(row[metric])


def _result(runs: CampaignRuns, campaign: str, series_label: str, point: str):
    series = next(s for s in CAMPAIGNS[campaign].series if s.label == series_label)
    return runs.results[series.key()][series.points.index(point)]


def _rounded(values: dict) -> dict:
    """A claim's figures for its reason, to three significant figures."""
    return {k: float(f"{v:.3g}") for k, v in values.items()}


def _first_in_band_s(data: pd.DataFrame, band: float = 0.05, start_s: float = 1.0) -> float:
    """Seconds after the step at which q first comes within ``band`` of its command (inf if never)."""
    t = data["time_s"].to_numpy()
    after = t >= start_s
    error = np.abs(data["q_rad_s"].to_numpy()[after] / np.deg2rad(1.0) - 1.0)
    inside = np.nonzero(error <= band)[0]
    return float(t[after][inside[0]] - start_s) if len(inside) else float("inf")


def departure_time_s(data: pd.DataFrame, signal: str, command: str, start_s: float, band: float = 0.1) -> float:
    """Seconds after the step at which the response leaves +-band of the command for good (NaN if it
    never does, or never gets inside): "diverges after about N seconds"."""
    t = data["time_s"].to_numpy()
    after = t >= start_s
    amplitude = float(np.max(np.abs(data[command].to_numpy()[after])))
    error = np.abs(data[signal].to_numpy()[after] - data[command].to_numpy()[after]) / amplitude
    inside = np.nonzero(error <= band)[0]
    if len(inside) == 0 or inside[-1] == len(error) - 1:
        return float("nan")
    return float(t[after][inside[-1] + 1] - start_s)


def thesis_claims(graded: pd.DataFrame, runs: CampaignRuns) -> pd.DataFrame:
    table = ClaimTable(graded)
    _chapter_7(table, graded, runs)
    _chapter_8(table, graded, runs)
    _chapter_9(table, graded, runs)
    audited_claims(table, graded, runs)
    table.rows += analysis_claims()
    return pd.DataFrame(table.rows, columns=COLUMNS)


def equation_variants() -> pd.DataFrame:
    """equation_variant_claims as a table: not claims of the thesis (it printed its equations, not these modes),
    so apart from thesis_claims."""
    return pd.DataFrame(equation_variant_claims(), columns=COLUMNS)


def _chapter_7(table: ClaimTable, graded: pd.DataFrame, runs: CampaignRuns) -> None:
    if table.has("ndi-no-outer-loop"):
        point = "0.9/40000"
        data = _result(runs, "ndi-no-outer-loop", "inversion alone", point).data
        after = data["time_s"].to_numpy() - 1.0
        q_deg_s = np.degrees(data["q_rad_s"].to_numpy())
        at_5_s = float(np.interp(5.0, after, q_deg_s)) if after[-1] >= 5.0 else float("nan")
        table.about("inversion alone at M 0.9 / 40,000 ft: an integrator in the first 5 s (q after 5 s over "
                    "5 deg/s)", "7.3, Fig. 7.3", 1.0, at_5_s / 5.0, "-", tolerance=0.15,
                    rule="ours: within 15 % of a pure integrator's ramp (the thesis prints no number)",
                    reason="the actuators' lag keeps it below a pure integrator (the thesis: 'not a pure integrator')")
        result = _result(runs, "ndi-no-outer-loop", "inversion alone", point)
        at_7_s = float(np.interp(7.0, after, q_deg_s)) if after[-1] >= 7.0 else float("nan")
        stop = f"; the run stops at {result.stop['time_s']:g} s: {result.stop['reason']}" if result.stop else ""
        table.about("inversion alone: after the first seconds q falls below the integrator's ramp as Mach and "
                    "altitude move (q 7 s after the step over 7 deg/s)", "7.3, Figs 7.3-7.5", 1.0, at_7_s / 7.0, "-",
                    bound="<", rule="below the integrator's ramp, as the thesis's figure shows",
                    reason="ours climbs above the ramp as the Mach falls away from the inversion's "
                                      f"point{stop}")
    if table.has("ndi-desired-dynamics"):
        table.about("PI NDI at cruise: overshoot above the civil 5 %", "7.5", 5.0,
                    _metric(graded, "ndi-desired-dynamics", "PI", "cruise", "overshoot_pct"), "%", bound=">",
                    reason="overshoot below 5 %")
        row = _row(graded, "ndi-desired-dynamics", "PI", "cruise")
        table.holds("PI NDI at cruise satisfies every Table 7.2 limit", "7.5, Fig. 7.7", bool(row["t72_pass"]),
                    f"Table 7.2 not met: {row['t72_reason']}")
        row = _row(graded, "ndi-desired-dynamics", "RQ", "cruise")
        table.holds("RQ NDI at cruise meets the military (Table 7.2) requirements very well", "7.5, Fig. 7.7",
                    bool(row["t72_pass"]), f"Table 7.2 not met: {row['t72_reason']}")
        for kind in ("P", "Tracking"):  # "apart from last few seconds when the responses diverge" (lines 2693-2694)
            result = _result(runs, "ndi-desired-dynamics", kind.upper(), "cruise")
            early = criteria.table_7_2(result_metrics(result.data, scenario_by_name("q-step"), 30.0, (1.0, 6.0)))
            late = _row(graded, "ndi-desired-dynamics", kind.upper(), "cruise")
            table.holds(f"{kind} NDI at cruise meets the military (Table 7.2) requirements but for the last seconds",
                        "7.5, Fig. 7.7 (lines 2693-2694)", early.passed and not bool(late["settled"]),
                        f"over the first 5 s: {early.reason or 'met'}; over 10 s a steady state: "
                        f"{bool(late['settled'])}", window="the first 5 s after the step (before 'the last few "
                        "seconds'), and the 10 s figure for the divergence",
                        rule="Table 7.2 met over the first half of the 10 s figure, and no steady state over all of it")
    if table.has("ndi-design-points"):
        errors = {p: abs(_metric(graded, "ndi-design-points", "PI designed at cruise", p, "steady_state_error_pct"))
                  if _metric(graded, "ndi-design-points", "PI designed at cruise", p, "final_value_ratio") > 0
                  else float("nan") for p in FOUR_POINTS}
        whole = {p: abs(_metric(graded, "ndi-design-points", "PI designed at cruise", p, "long_steady_state_error_pct"))
                 for p in FOUR_POINTS}
        table.about("PI NDI designed at cruise converges at all four points with a small steady-state error (the "
                    "worst point's)", "7.6, Fig. 7.10 (lines 2734-2736)", SMALL_ERROR_PCT,
                    max(errors.values(), key=lambda e: np.nan_to_num(e, nan=np.inf)), "%", bound="<",
                    rule=SMALL_ERROR_RULE, reason=f"|steady-state errors| (%) {_rounded(errors)}; nan: no steady state",
                    whole_run=max(whole.values()))
        others = [k for k in ("P", "RQ", "TRACKING")
                  if all(_metric(graded, "ndi-design-points", f"{k} designed at {d}", p, "final_value_ratio") > 0
                         for d in FOUR_POINTS for p in FOUR_POINTS)]
        table.holds("P, RQ and tracking NDI cannot cope with the envelope whatever the design point (each fails "
                    "somewhere)", "7.6, Figs 7.10-7.13", not others,
                    f"{', '.join(others)} reach a steady state at every point in the 10 s window")
    if table.has("ndi-lateral"):
        p_overshoot = {k: _metric(graded, "ndi-lateral", f"{k} p", "cruise", "overshoot_pct")
                       for k in ("P", "PI", "RQ", "TRACKING")}
        table.holds("lateral NDI, p step at cruise: PI has the largest overshoot", "7.7, Fig. 7.14",
                    max(p_overshoot, key=p_overshoot.get) == "PI", f"overshoots {p_overshoot}")
        p_error = {k: abs(_metric(graded, "ndi-lateral", f"{k} p", "cruise", "steady_state_error_pct"))
                   for k in ("P", "PI", "RQ", "TRACKING")}
        table.holds("lateral NDI, p step at cruise: PI has the smallest steady-state error", "7.7, Fig. 7.14",
                    min(p_error, key=p_error.get) == "PI", f"|errors| {p_error}")
        growth = []
        for kind in ("P", "PI", "RQ", "TRACKING"):
            data = _result(runs, "ndi-lateral", f"{kind} r", "cruise").data
            window_end = 1.0 + STEP_WINDOW_S
            t, r = data["time_s"].to_numpy(), data["r_rad_s"].to_numpy()
            end, two_before = np.interp(window_end, t, r), np.interp(window_end - 2.0, t, r)
            growth.append(abs(end - data["r_cmd_rad_s"].iloc[-1]) - abs(two_before - data["r_cmd_rad_s"].iloc[-1]))
        table.holds("lateral NDI, r step at cruise: every r response diverges in the last 2 s of the figure",
                    "7.7, Fig. 7.15", all(g > 0 for g in growth),
                    "an r response still approaches its command in the last 2 s of the 10 s window")


def _chapter_8(table: ClaimTable, graded: pd.DataFrame, runs: CampaignRuns) -> None:
    cruise = CHAPTER_8_CRUISE
    if table.has("smc-gain-cruise"):
        from controllers import make_controller
        from controllers.smc import uncertainty_bounds
        from harness.state import STATE_FIELDS, State

        data = _result(runs, "smc-gain-cruise", "k = 0.01", cruise).data
        pulse = (data["time_s"] >= 1.0) & (data["time_s"] <= 6.0)
        states = State(data.loc[pulse, list(STATE_FIELDS)].to_numpy().T)
        controller = make_controller("smc-sign", {"k": 0.01, "design_point": cruise})
        bounds = uncertainty_bounds()
        q_bound = float(np.max(bounds.Q(states, controller.f_star(states), controller.g_star())))
        table.about("SMC at chapter 8's cruise, 1 deg/s pulse: the bound Q of (8.45) stays below 0.45",
                    "8.2.2, Fig. 8.1", 0.45, q_bound, "rad/s^2", bound="<", reason="Q above 0.45")
        table.about("SMC at chapter 8's cruise, 1 deg/s pulse: F of (8.46) stays below 0.07", "8.2.2, Fig. 8.4",
                    0.07, float(np.max(bounds.F(states))), "rad/s^2", bound="<", reason="F above 0.07")
        hold = (data["time_s"] > 4.0) & (data["time_s"] < 6.0)
        chatter = float(np.ptp(data["q_rad_s"][hold]) / np.deg2rad(1.0) * 100.0)
        table.about("SMC with the sign function, k = 0.01, at chapter 8's cruise: chattering below 5 % of the command",
                    "8.2.2", 5.0, chatter / 2.0, "%", bound="<", reason="q's chatter (half its peak to peak) in the "
                    "last 2 s of the pulse above 5 %", window="the last 2 s of the 5 s pulse",
                    rule="the thesis's 5 %, read as half q's peak to peak, as every verdict reads a chatter")
        chatters = []
        for k in ("0.45", "0.07", "0.01"):
            d = _result(runs, "smc-gain-cruise", f"k = {k}", cruise).data
            chatters.append(float(np.ptp(d["q_rad_s"][(d["time_s"] > 4.0) & (d["time_s"] < 6.0)])))
        table.holds("SMC (sign): the chattering grows with k (k = 0.45, 0.07, 0.01)", "8.2.2, Figs 8.3-8.6",
                    chatters[0] > chatters[1] > chatters[2], "chattering does not fall with k")
    if table.has("smc-gain-points"):
        reached = _metric(graded, "smc-gain-points", "k = 0.01", "approach", "steady_state_error_pct")
        table.about("SMC (sign), k = 0.01, at approach: the response cannot reach the command (error at the end of "
                    "the pulse)", "8.2.2, Fig. 8.8", 5.0, reached, "%", bound=">",
                    reason="within 5 % of the command by the end of the pulse",
                    rule="'cannot reach' read as more than 5 % off at the end of the pulse (the chatter claim's 5 %)")
        worst = max(abs(_metric(graded, "smc-gain-points", "k = 0.03", p, "steady_state_error_pct"))
                    for p in FOUR_POINTS)
        table.about("SMC (sign), k = 0.03: every point converges to the command (worst error at the end of the "
                    "pulse)", "8.2.2, Fig. 8.9", 5.0, worst, "%", bound="<", reason="a point ends the pulse off the "
                    "command by more than 5 %", rule="'converges' read as within 5 % at the end of the pulse")
        for point in FOUR_POINTS:
            reach = {k: _first_in_band_s(_result(runs, "smc-gain-points", f"k = {k}", point).data)
                     for k in ("0.01", "0.03")}
            table.holds(f"SMC (sign) at {point}: k = 0.03 settles sooner than k = 0.01", "8.2.2, Figs 8.8-8.9 "
                        "(line 3445)", reach["0.03"] < reach["0.01"], f"first inside 5 % of the command (s after the "
                        f"step) {_rounded(reach)}", window="the 5 s pulse",
                        rule="settling read as first reaching 5 % of the command: a chatter wider than the band leaves "
                             "the 5 % settling time to chance; never reaching counts as the longest")
    if table.has("smc-smoothing"):
        for metric, value, unit, label in (("rise_time_s", "2", "s", "rise time"),
                                           ("settling_time_5pct_s", "2", "s", "settling time"),
                                           ("overshoot_pct", "2", "%", "overshoot")):
            table.about(f"smoothed SMC (k = 0.01) at chapter 8's cruise, 1 deg/s pulse: {label}", "8.2.3", value,
                        _metric(graded, "smc-smoothing", "smoothed", cruise, metric), unit,
                        reason="our plant and actuators are not the thesis's Simulink model; see the smc-smoothing "
                               "figure")
    if table.has("smc-p-term"):
        table.holds("the P term makes the smoothed SMC converge faster (rise time)", "8.2.4, Fig. 8.13",
                    _metric(graded, "smc-p-term", "P-SMC", cruise, "rise_time_s")
                    < _metric(graded, "smc-p-term", "SMC", cruise, "rise_time_s"), "P-SMC rises no faster")
    if table.has("smc-variants"):
        table.holds("the integral term shortens the rise and brings a big overshoot (PI-SMC against P-SMC)",
                    "8.2.4, Fig. 8.14",
                    _metric(graded, "smc-variants", "PI-SMC", cruise, "rise_time_s")
                    < _metric(graded, "smc-variants", "P-SMC", cruise, "rise_time_s")
                    and _metric(graded, "smc-variants", "PI-SMC", cruise, "overshoot_pct")
                    > _metric(graded, "smc-variants", "P-SMC", cruise, "overshoot_pct") + 5.0,
                    "PI-SMC's rise is not shorter or its overshoot not 5 points above P-SMC's",
                    rule="'big overshoot' read as 5 points above P-SMC's")
    if table.has("pi-ndi-vs-pi-smc"):
        for metric, label in (("rise_time_s", "a slightly shorter rise"), ("overshoot_pct", "less overshoot")):
            table.holds(f"PI SMC against PI NDI at chapter 8's cruise: {label}", "8.2.4, Fig. 8.15",
                        _metric(graded, "pi-ndi-vs-pi-smc", "PI SMC", cruise, metric)
                        < _metric(graded, "pi-ndi-vs-pi-smc", "PI NDI", cruise, metric),
                        f"PI SMC's {metric} is not below PI NDI's")
        settle = {s: _metric(graded, "pi-ndi-vs-pi-smc", s, cruise, "settling_time_5pct_s") for s in ("PI SMC", "PI NDI")}
        table.holds("PI SMC against PI NDI at chapter 8's cruise: a shorter settling", "8.2.4, Fig. 8.15 (line 3629)",
                    settle["PI SMC"] < settle["PI NDI"], f"5 % settling (s) {_rounded(settle)}")
        error = {s: _metric(graded, "pi-ndi-vs-pi-smc", s, cruise, "steady_state_error_pct") for s in ("PI SMC", "PI NDI")}
        table.about("PI SMC against PI NDI at chapter 8's cruise: the steady-state error keeps the same (difference)",
                    "8.2.4, Fig. 8.15 (lines 3630-3631)", 0.0, error["PI SMC"] - error["PI NDI"], "%", tolerance=0.5,
                    rule="'the same' read as within 0.5 points: the precision of the thesis's '2 %'",
                    reason=f"steady-state errors (%) {_rounded(error)}")
    if table.has("smc-four-points"):
        overshoot = {p: _metric(graded, "smc-four-points", "PI-SMC", p, "overshoot_pct") for p in FOUR_POINTS}
        table.holds("PI-SMC at the four points: the big overshoot is at climb", "8.2.5, Fig. 8.18",
                    max(overshoot, key=overshoot.get) == "climb", f"overshoots {_rounded(overshoot)}")
        for point in FOUR_POINTS:
            table.about(f"PI-SMC at {point}: a small steady-state error", "8.2.5, Fig. 8.18 (lines 3679-3683)",
                        SMALL_ERROR_PCT, abs(_metric(graded, "smc-four-points", "PI-SMC", point, "steady_state_error_pct")),
                        "%", bound="<", rule=SMALL_ERROR_RULE, reason="an error above 5.5 %",
                        whole_run=abs(_metric(graded, "smc-four-points", "PI-SMC", point, "long_steady_state_error_pct")))
        for label, reason in (("SMC", "cannot cope with some flight points"), ("P-SMC", "still diverges")):
            settled = [bool(_row(graded, "smc-four-points", label, p)["settled"]) for p in FOUR_POINTS]
            table.holds(f"{label} at the four points {reason} (a point without a steady state)",
                        "8.2.5, Figs 8.16, 8.17", not all(settled), "a steady state at all four points in the window")


def _chapter_9(table: ClaimTable, graded: pd.DataFrame, runs: CampaignRuns) -> None:
    if table.has("adaptive-mach"):
        table.window = "the whole 30 s run (Fig. 9.5: 'for 30 seconds')"
        point = "0.75/40000"
        data = _result(runs, "adaptive-mach", "gain 1", point).data
        table.about("adaptive NDI, update gain 1: q diverges after about 8 s", "9.4, Fig. 9.5", "8",
                    departure_time_s(data, "q_rad_s", "q_cmd_rad_s", 1.0), "s",
                    reason="our Mach estimate converges at another rate (docs/controllers.md: the regressor is small)")
        table.about("adaptive NDI, update gain 100: q holds the demand over the 30 s run", "9.4, Fig. 9.5", 5.0,
                    abs(_metric(graded, "adaptive-mach", "gain 100", point, "steady_state_error_pct")), "%",
                    bound="<", reason="q ends more than 5 % off the demand",
                    rule="'holds the demand' read as within 5 % of it")
        halves = []
        for gain in ("1", "10", "50", "100"):
            d = _result(runs, "adaptive-mach", f"gain {gain}", point).data
            error = np.abs(d["mach_estimate"] - d["mach"]).to_numpy()
            below = np.nonzero(error <= error[0] / 2)[0]
            halves.append(float(d["time_s"].iloc[below[0]]) if len(below) else np.inf)
        table.holds("adaptive NDI: the Mach estimate converges faster as the update gain rises", "9.4, Fig. 9.4",
                    all(a >= b for a, b in zip(halves, halves[1:])), f"times to halve the error {halves}")
        table.window = ClaimTable(graded).window
    if table.has("do-disturbance"):
        for point in FOUR_POINTS:
            data = _result(runs, "do-disturbance", "DO-SMC", point).data
            known = "disturbance_true_rad_s2" in data  # the native plant's own (harness.plant.disturbance)
            error = data["disturbance_estimate_rad_s2"] - data["disturbance_true_rad_s2"] if known else None
            table.about(f"DO-SMC at {point}: steady error of the disturbance estimate below 0.05", "9.5", 0.05,
                        float(np.nanmax(np.abs(error.iloc[-500:]))) if known else float("nan"), "rad/s^2", bound="<",
                        reason="estimate error above 0.05", native_only=True,
                        why_missing="no value: the true disturbance is known on the native plant only")
    if table.has("do-smc-vs-smc"):
        for point in FOUR_POINTS:
            table.about(f"DO-SMC at {point}: steady-state error within 2 %", "9.5", 2.0,
                        abs(_metric(graded, "do-smc-vs-smc", "DO-SMC", point, "steady_state_error_pct")), "%",
                        bound="<", reason="steady-state error above 2 %: slow convergence with k = 0.005",
                        whole_run=abs(_metric(graded, "do-smc-vs-smc", "DO-SMC", point, "long_steady_state_error_pct")))
    if table.has("appendix-c"):
        worst, worst_whole = (max(abs(_metric(graded, "appendix-c", "DO-SMC", p, column)) for p in APPENDIX_C_POINTS)
                              for column in ("steady_state_error_pct", "long_steady_state_error_pct"))
        table.about("DO-SMC, k = 0.005, copes over the envelope (worst steady-state error at FC5-FC10)",
                    "9.5, Fig. C.1", 2.0, worst, "%", bound="<", reason="a condition ends more than 2 % off the demand",
                    rule="'copes' read as the 2 % of 9.5", whole_run=worst_whole)
    if table.has("best-of-each"):
        for point in FOUR_POINTS:
            table.about(f"adaptive P-SMC at {point}: rise time about 1 s", "9.5", "1",
                        _metric(graded, "best-of-each", "adaptive P-SMC", point, "rise_time_s"), "s")
            table.about(f"adaptive P-SMC at {point}: settling time about 1.5 s", "9.5, 9.6.1", 1.5,
                        _metric(graded, "best-of-each", "adaptive P-SMC", point, "settling_time_5pct_s"), "s",
                        tolerance=0.5, reason="settles outside 1.0-2.0 s",
                        rule="'about 1 s ... about 1.5 s' in one sentence (line 4424) read alike, to its coarser "
                             "printed precision: +-0.5 s")
            table.about(f"adaptive P-SMC at {point}: steady-state error within 2 %", "9.5", 2.0,
                        abs(_metric(graded, "best-of-each", "adaptive P-SMC", point, "steady_state_error_pct")), "%",
                        bound="<", reason="the observer leaves a slowly varying disturbance residual",
                        whole_run=abs(_metric(graded, "best-of-each", "adaptive P-SMC", point,
                                              "long_steady_state_error_pct")))
            table.about(f"adaptive P-SMC at {point}: almost no overshoot", "9.5, 9.6.1", ALMOST_NONE_PCT,
                        _metric(graded, "best-of-each", "adaptive P-SMC", point, "overshoot_pct"), "%", bound="<",
                        reason="overshoot above 1 %", rule=ALMOST_NONE_RULE)
            laws = ("PI NDI", "PI SMC", "adaptive P-SMC")
            figures = {m: {law: _metric(graded, "best-of-each", law, point, m) for law in laws}
                       for m in ("overshoot_pct", "rise_time_s", "settling_time_5pct_s")}
            for metric, label in (("overshoot_pct", "less overshoot"), ("rise_time_s", "a slightly quicker rise")):
                table.holds(f"PI SMC against PI NDI at {point}: {label}", "9.6.1, Fig. 9.13 (lines 4489-4491)",
                            figures[metric]["PI SMC"] < figures[metric]["PI NDI"],
                            f"{metric} {_rounded(figures[metric])}")
            settle = {law: np.nan_to_num(v, nan=np.inf) for law, v in figures["settling_time_5pct_s"].items()}
            table.holds(f"adaptive P-SMC at {point}: the shortest settling of the three", "9.6.1, Fig. 9.13 "
                        "(lines 4492-4494)", min(settle, key=settle.get) == "adaptive P-SMC",
                        f"5 % settling (s) {_rounded(figures['settling_time_5pct_s'])}",
                        rule="5 % settling against the demand; never settling counts as the longest")
        # 9.6.1: "from 2 % to 0 at cruise, from 5 % to 2 % at approach", PI NDI and PI SMC alike
        for series, values in (("PI NDI", {"cruise": 2.0, "approach": 5.0}), ("PI SMC", {"cruise": 2.0, "approach": 5.0}),
                               ("adaptive P-SMC", {"cruise": 0.0, "approach": 2.0})):
            for point, value in values.items():
                for column, window in (("steady_state_error_pct", "10 s window, the thesis's figures"),
                                       ("long_steady_state_error_pct", "whole 30 s run")):
                    ours = abs(_metric(graded, "best-of-each", series, point, column))
                    table.about(f"{series} at {point}: steady-state error about {value:g} % ({window})", "9.6.1",
                                f"{value:g}", ours, "%",
                                reason="the error keeps growing after the thesis's figure window (see 'Verdicts that "
                                       "depend on the window')" if column.startswith("long") else
                                       "our plant is not the thesis's Simulink model")
    if table.has("m08-comparison"):
        point = "0.8/40000"
        data = _result(runs, "m08-comparison", "P NDI", point).data
        peak = int(np.argmax(data["q_rad_s"].to_numpy()))
        ratio = data["q_rad_s"].iloc[peak] / data["q_cmd_rad_s"].iloc[-1]
        departure = departure_time_s(data, "q_rad_s", "q_cmd_rad_s", 1.0)
        table.about("P NDI at M 0.8 / 40,000 ft diverges after about 6 s (leaves 10 % of the command for good)",
                    "9.6.2, Fig. 9.14", "6", departure, "s",
                    reason=f"ours peaks {data['time_s'].iloc[peak] - 1.0:.3g} s after the step at {ratio:.3g} x the "
                           f"command, then falls through it and leaves it for good {departure:.3g} s after the step")
        for series in ("adaptive P NDI", "adaptive P-SMC"):
            table.about(f"{series} at M 0.8 / 40,000 ft stays near the command", "9.6.2, Fig. 9.14", 5.0,
                        abs(_metric(graded, "m08-comparison", series, point, "steady_state_error_pct")), "%",
                        bound="<", reason="ends more than 5 % off the command",
                        rule="'near the command' read as within 5 % of it")
        table.about("adaptive P-SMC at M 0.8 / 40,000 ft: almost no steady-state error", "9.6.2", ALMOST_NONE_PCT,
                    abs(_metric(graded, "m08-comparison", "adaptive P-SMC", point, "steady_state_error_pct")), "%",
                    bound="<", reason="steady-state error above 1 %", rule=ALMOST_NONE_RULE)
        row = _row(graded, "m08-comparison", "adaptive P NDI", point)
        table.holds("adaptive P NDI at M 0.8 / 40,000 ft exceeds the demand, then converges", "9.6.2, Fig. 9.14 "
                    "(lines 4545-4547)", bool(row["overshoot_pct"] > 0.0 and row["settled"]),
                    f"overshoot {row['overshoot_pct']:.3g} %, steady state in the window: {bool(row['settled'])}",
                    rule="an overshoot above the demand and a steady state in the window")
