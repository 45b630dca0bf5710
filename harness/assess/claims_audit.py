"""The thesis's claims that a line-by-line audit of chapters 7-9 found untabled, each with its thesis line, read
under the table's rules (harness.assess.claim_table) beside the others (harness.assess.claims): the reference
model's desired dynamics (lines 2700, 2816), PI NDI against the others over the whole run (2861), the sign SMC's
gain (3433, 3439-3444), the P term at the four points (3677), the adaptive SMC against the original (4392), the
DO-SMC with and without its P term (Figs 9.10-9.12, lines 4429-4434, with Appendix C), the three best laws (4493,
4497) and the M 0.8 comparison (4547)."""

from __future__ import annotations

import numpy as np

from harness.assess.campaigns import APPENDIX_C_POINTS, CHAPTER_8_CRUISE, FOUR_POINTS
from harness.assess.claim_table import ALMOST_NONE_PCT, ALMOST_NONE_RULE, SMALL_ERROR_PCT, SMALL_ERROR_RULE

KINDS = ("P", "PI", "RQ", "TRACKING")
WHOLE_RUN = "the whole 30 s run"
PULSE = "the 5 s pulse"


def audited_claims(table, graded, runs) -> None:
    from harness.assess.claims import _metric, _result, _rounded, _row

    def metric(campaign, series, point, column):
        return _metric(graded, campaign, series, point, column)

    if table.has("ndi-reference-model"):
        p, tracking = (_result(runs, "ndi-reference-model", k, "cruise").data for k in ("P", "TRACKING"))
        step = (p["time_s"] >= 1.0) & (p["time_s"] <= 11.0)
        apart = float(np.max(np.abs(p["q_rad_s"][step] - tracking["q_rad_s"][step]))) / np.deg2rad(1.0) * 100.0
        table.about("with the reference model, the tracking desired dynamics differ from the proportional (largest "
                    "q difference, % of the command)", "7.5, Figs 7.8-7.9 (line 2700)", ALMOST_NONE_PCT, apart, "%",
                    bound=">", reason="P and Tracking NDI give the same response within 1 % of the command",
                    rule="'different' read as apart by more than 1 % of the command: the civil settling band")
        errors = {k: abs(metric("ndi-reference-model", k, "cruise", "steady_state_error_pct")) for k in KINDS}
        table.holds("with the reference model, PI has the smallest steady-state error and P, Tracking and RQ bigger",
                    "7.5, Fig. 7.9 (lines 2815-2816)", min(errors, key=lambda k: np.nan_to_num(errors[k], nan=np.inf))
                    == "PI", f"|steady-state errors| (%) {_rounded(errors)}")
        table.about("with the reference model, all four desired dynamics retain the command very well (the worst "
                    "|steady-state error|)", "7.5, Fig. 7.9 (lines 2816-2817)", 2.0,
                    max(errors.values(), key=lambda e: np.nan_to_num(e, nan=np.inf)), "%", bound="<",
                    reason=f"|steady-state errors| (%) {_rounded(errors)}",
                    rule="'very well' read as within 2 %, the thesis's own 'within 2 %' (9.5)")
    if table.has("ndi-desired-dynamics"):
        whole = abs(metric("ndi-desired-dynamics", "PI", "cruise", "long_steady_state_error_pct"))
        table.about("PI NDI at cruise maintains the command all the time (|steady-state error| over the whole run)",
                    "7.8 (lines 2860-2862)", SMALL_ERROR_PCT, whole, "%", bound="<", window=WHOLE_RUN,
                    rule=SMALL_ERROR_RULE, reason="PI NDI drifts off the command after the figure's window")
        settled = {k: bool(_row(graded, "ndi-desired-dynamics", k, "cruise")["long_settled"]) for k in ("P", "RQ", "TRACKING")}
        table.holds("P, RQ and Tracking NDI at cruise diverge in the last seconds (no steady state over the whole run)",
                    "7.8 (lines 2861-2862)", not any(settled.values()), f"a steady state over the whole run: {settled}",
                    window=WHOLE_RUN)
    if table.has("smc-gain-cruise"):
        settle = {k: metric("smc-gain-cruise", f"k = {k}", CHAPTER_8_CRUISE, "settling_time_5pct_s")
                  for k in ("0.45", "0.07", "0.01")}
        times = [np.nan_to_num(settle[k], nan=np.inf) for k in ("0.45", "0.07", "0.01")]
        table.holds("SMC (sign): the settling time falls as the gain k rises (k = 0.45, 0.07, 0.01)",
                    "8.2.2 (lines 3433-3435)", times[0] <= times[1] <= times[2] and times[0] < times[2],
                    f"5 % settling (s) {_rounded(settle)}", window=PULSE,
                    rule="'inversely proportional' read as falling with k; never settling counts as the longest")
    if table.has("smc-gain-points"):
        row = _row(graded, "smc-gain-points", "k = 0.01", "descent")
        table.holds("SMC (sign), k = 0.01, at descent: converges slower and starts to diverge at the last second (no "
                    "steady state at the end of the pulse)", "8.2.2, Fig. 8.8 (lines 3440-3441)", not bool(row["settled"]),
                    "a steady state at the end of the pulse", window=PULSE)
        chatter = {k: {p: metric("smc-gain-points", f"k = {k}", p, "chatter_pp_pct") for p in FOUR_POINTS}
                   for k in ("0.01", "0.03")}
        table.holds("SMC (sign), k = 0.03: all the chattering becomes larger than with k = 0.01", "8.2.2, Fig. 8.9 "
                    "(lines 3444-3445)", all(chatter["0.03"][p] > chatter["0.01"][p] for p in FOUR_POINTS),
                    f"chatter peak to peak (%) k = 0.01 {_rounded(chatter['0.01'])}, k = 0.03 "
                    f"{_rounded(chatter['0.03'])}", window="the last quarter of the 5 s pulse")
    if table.has("smc-four-points"):
        rise = {s: {p: metric("smc-four-points", s, p, "rise_time_s") for p in FOUR_POINTS} for s in ("SMC", "P-SMC")}
        table.holds("the P term reduces the rise times at the four points (P-SMC against SMC)", "8.2.5, Figs 8.16-8.17 "
                    "(lines 3677-3678)", all(rise["P-SMC"][p] < rise["SMC"][p] for p in FOUR_POINTS),
                    f"rise (s) SMC {_rounded(rise['SMC'])}, P-SMC {_rounded(rise['P-SMC'])}")
    if table.has("do-smc-vs-smc"):
        chatter = max(metric("do-smc-vs-smc", "DO-SMC", p, "chatter_pp_pct") for p in FOUR_POINTS) / 2.0
        table.about("the adaptive SMC (DO-SMC) completely prevents chattering at the four points (its worst chatter, "
                    "half the peak to peak)", "9.5, Fig. 9.8 (lines 4392-4393)", ALMOST_NONE_PCT, chatter, "%",
                    bound="<", rule=ALMOST_NONE_RULE, reason="DO-SMC chatters")
        held = {p: abs(metric("do-smc-vs-smc", "SMC", p, "steady_state_error_pct")) for p in FOUR_POINTS}
        table.holds("the original SMC cannot maintain the command at the non-nominal points (the four, away from its "
                    "design point)", "9.5, Fig. 9.8 (lines 4393-4394)",
                    all(not e <= 2.0 for e in held.values()), f"|steady-state errors| (%) {_rounded(held)}",
                    rule="'cannot maintain' read as off by more than 2 % (or no steady state) at every such point")
    if table.has("do-smc-p-term"):
        _p_term_block(table, graded, runs, metric, _result, _rounded)
    if table.has("appendix-c"):
        worst = max(abs(metric("appendix-c", "adaptive P-SMC", p, "steady_state_error_pct")) for p in APPENDIX_C_POINTS)
        worst_whole = max(abs(metric("appendix-c", "adaptive P-SMC", p, "long_steady_state_error_pct"))
                          for p in APPENDIX_C_POINTS)
        table.about("the adaptive P-SMC holds within 2 % at the further points of Appendix C (FC5-FC10, the worst)",
                    "9.5 (line 4436), Fig. C.2", 2.0, worst, "%", bound="<", whole_run=worst_whole,
                    reason="a condition ends more than 2 % off the demand")
    if table.has("best-of-each"):
        rise = {s: {p: metric("best-of-each", s, p, "rise_time_s") for p in FOUR_POINTS}
                for s in ("PI NDI", "PI SMC", "adaptive P-SMC")}
        table.holds("the adaptive P-SMC has a little more rise time than PI NDI and PI SMC at every point",
                    "9.6.1, Fig. 9.13 (lines 4493-4494)",
                    all(rise["adaptive P-SMC"][p] > max(rise["PI NDI"][p], rise["PI SMC"][p]) for p in FOUR_POINTS),
                    f"rise (s) {_rounded({s: max(v.values()) for s, v in rise.items()})} (the slowest point's)")
        gap = max(abs(metric("best-of-each", "PI NDI", p, "steady_state_error_pct")
                      - metric("best-of-each", "PI SMC", p, "steady_state_error_pct")) for p in FOUR_POINTS)
        table.about("PI NDI and PI SMC have similar steady-state errors at the four points (the largest difference)",
                    "9.6.1 (lines 4497-4498)", 0.0, gap, "%", tolerance=0.5,
                    rule="'similar' read as within 0.5 points: the precision of the thesis's '2 %'",
                    reason="the two laws' errors part by more than 0.5 points")
    if table.has("m08-comparison"):
        point = "0.8/40000"
        laws = ("P NDI", "adaptive P NDI", "adaptive P-SMC")
        errors = {s: abs(metric("m08-comparison", s, point, "steady_state_error_pct")) for s in laws}
        table.holds("at M 0.8 / 40,000 ft the adaptive P-SMC has the best steady state of the three",
                    "9.6.2, Fig. 9.14 (lines 4547-4548)",
                    min(errors, key=lambda s: np.nan_to_num(errors[s], nan=np.inf)) == "adaptive P-SMC",
                    f"|steady-state errors| (%) {_rounded(errors)}")
        rise = {s: metric("m08-comparison", s, point, "rise_time_s") for s in laws}
        table.holds("at M 0.8 / 40,000 ft the three have similar transient behaviour (rise times within a factor 2)",
                    "9.6.2, Fig. 9.14 (line 4548)", max(rise.values()) <= 2.0 * min(rise.values()),
                    f"rise (s) {_rounded(rise)}", rule="'similar' read as rise times within a factor 2 of each other")


def _p_term_block(table, graded, runs, metric, result_of, rounded) -> None:
    """Figs 9.10-9.12: the DO-SMC with its P term (kp = 1.5) against without, and the former at the four points."""
    activity = {s: {p: metric("do-smc-p-term", s, p, "control_activity_pct") for p in FOUR_POINTS}
                for s in ("DO-SMC", "DO-SMC-P")}
    table.holds("the P term makes the control inputs slightly more intensive (mean elevator rate, every point)",
                "9.5, Fig. 9.11 (lines 4429-4430)", all(activity["DO-SMC-P"][p] > activity["DO-SMC"][p]
                                                        for p in FOUR_POINTS),
                f"mean elevator rate (% of the limit) DO-SMC {rounded(activity['DO-SMC'])}, DO-SMC-P "
                f"{rounded(activity['DO-SMC-P'])}")
    peaks = {}
    for p in FOUR_POINTS:
        with_p, without = (result_of(runs, "do-smc-p-term", s, p).data for s in ("DO-SMC-P", "DO-SMC"))
        peaks[p] = float(np.max(np.abs(with_p["elevator_rad"])) / max(np.max(np.abs(without["elevator_rad"])), 1e-12))
    table.holds("the control inputs with and without the P term keep a similar magnitude (peak elevator ratio within "
                "0.5-2)", "9.5, Fig. 9.11 (line 4430)", all(0.5 <= r <= 2.0 for r in peaks.values()),
                f"peak |elevator| with P over without {rounded(peaks)}", rule="'similar' read as within a factor 2")
    overshoot = max(metric("do-smc-p-term", "DO-SMC-P", p, "overshoot_pct") for p in FOUR_POINTS)
    table.about("Fig. 9.12: the adaptive P-SMC has almost no overshoot at the four points (the worst)",
                "9.5, Fig. 9.12 (line 4432)", ALMOST_NONE_PCT, overshoot, "%", bound="<", rule=ALMOST_NONE_RULE,
                reason="an overshoot above 1 %")
    rises = [metric("do-smc-p-term", "DO-SMC-P", p, "rise_time_s") for p in FOUR_POINTS]
    settles = [metric("do-smc-p-term", "DO-SMC-P", p, "settling_time_5pct_s") for p in FOUR_POINTS]
    alike = "'about 1 s ... about 1.5 s' in one sentence (lines 4433-4434) read alike, to its coarser precision: +-0.5 s"
    for label, values, thesis in (("rise time about 1 s", rises, 1.0), ("settling time about 1.5 s", settles, 1.5)):
        worst = max(values, key=lambda v: abs(v - thesis))
        table.about(f"Fig. 9.12: the adaptive P-SMC's {label} at the four points (the farthest)",
                    "9.5, Fig. 9.12 (lines 4433-4434)", thesis, worst, "s", tolerance=0.5, rule=alike,
                    reason=f"{label.split(' about')[0]} outside {thesis - 0.5:g}-{thesis + 0.5:g} s")
    worst = max(abs(metric("do-smc-p-term", "DO-SMC-P", p, "steady_state_error_pct")) for p in FOUR_POINTS)
    worst_whole = max(abs(metric("do-smc-p-term", "DO-SMC-P", p, "long_steady_state_error_pct")) for p in FOUR_POINTS)
    table.about("Fig. 9.12: the adaptive P-SMC's steady-state error within 2 % throughout (the worst point)",
                "9.5, Fig. 9.12 (lines 4434-4435)", 2.0, worst, "%", bound="<", whole_run=worst_whole,
                reason="a point ends more than 2 % off the demand")
