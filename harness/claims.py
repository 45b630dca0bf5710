"""Every numeric claim the thesis's text makes about the assessed runs, beside our value.

Columns: claim, thesis_section, thesis_value, ours_value, unit, difference, reason. A claim given as a
bound ("within 2 %", "less than 0.05") has the bound as its value and ``difference`` says whether ours
keeps it; ``reason`` explains, in one line, a claim that ours does not match.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from harness.campaigns import CAMPAIGNS, CampaignRuns, FOUR_POINTS

_COLUMNS = ["claim", "thesis_section", "thesis_value", "ours_value", "unit", "difference", "reason"]


def _metric(graded: pd.DataFrame, campaign: str, series: str, point: str, metric: str) -> float:
    row = graded[(graded["campaign"] == campaign) & (graded["series"] == series) & (graded["point"] == point)]
    if row.empty or row.iloc[0][metric] is None:
        return float("nan")
    return float(row.iloc[0][metric])


def _result(runs: CampaignRuns, campaign: str, series_label: str, point: str):
    series = next(s for s in CAMPAIGNS[campaign].series if s.label == series_label)
    return runs.results[series.key()][series.points.index(point)]


def thesis_claims(graded: pd.DataFrame, runs: CampaignRuns) -> pd.DataFrame:
    rows = []

    def about(claim, section, thesis, ours, unit, tolerance=None, bound=None, reason=""):
        """A claim with a value (compared within ``tolerance``) or a bound ('<' or '>')."""
        if bound is not None:
            kept = ours < thesis if bound == "<" else ours > thesis
            difference = "kept" if kept else "not kept"
            if kept:
                reason = ""
        else:
            difference = ours - thesis
            if tolerance is not None and abs(difference) <= tolerance:
                reason = ""
        rows.append({"claim": claim, "thesis_section": section,
                     "thesis_value": f"{bound} {thesis:g}" if bound else thesis, "ours_value": ours, "unit": unit,
                     "difference": difference, "reason": reason if not (isinstance(ours, float) and np.isnan(ours)) else
                     "not run in this assessment"})

    if "smc-smoothing" in set(graded["campaign"]):
        for metric, value, unit, label in (("rise_time_s", 2.0, "s", "rise time"),
                                           ("settling_time_5pct_s", 2.0, "s", "settling time"),
                                           ("overshoot_pct", 2.0, "%", "overshoot")):
            about(f"smoothed SMC (k = 0.01) at cruise, 1 deg/s pulse: {label}", "8.2.3", value,
                  _metric(graded, "smc-smoothing", "smoothed", "cruise", metric), unit, tolerance=0.5,
                  reason="our plant and actuators are not the thesis's Simulink model; see the smc-smoothing figure")
    if "best-of-each" in set(graded["campaign"]):
        for point in FOUR_POINTS:
            about(f"adaptive P-SMC at {point}: rise time about 1 s", "9.6.1", 1.0,
                  _metric(graded, "best-of-each", "adaptive P-SMC", point, "rise_time_s"), "s", tolerance=0.25,
                  reason="rise time differs by more than 0.25 s")
            about(f"adaptive P-SMC at {point}: settling time about 1.5 s", "9.6.1", 1.5,
                  _metric(graded, "best-of-each", "adaptive P-SMC", point, "settling_time_5pct_s"), "s",
                  tolerance=0.5, reason="5 % settling differs by more than 0.5 s")
            about(f"adaptive P-SMC at {point}: steady-state error within 2 %", "9.5, 9.6.1", 2.0,
                  abs(_metric(graded, "best-of-each", "adaptive P-SMC", point, "steady_state_error_pct")), "%",
                  bound="<", reason="the observer leaves a slowly varying disturbance residual")
            about(f"adaptive P-SMC at {point}: almost no overshoot", "9.6.1", 1.0,
                  _metric(graded, "best-of-each", "adaptive P-SMC", point, "overshoot_pct"), "%", bound="<",
                  reason="overshoot above 1 %")
    if "ndi-desired-dynamics" in set(graded["campaign"]):
        about("PI NDI at cruise: overshoot above the civil 5 %", "7.5", 5.0,
              _metric(graded, "ndi-desired-dynamics", "PI", "cruise", "overshoot_pct"), "%", bound=">",
              reason="overshoot below 5 %")
        pi_rows = graded[(graded["campaign"] == "ndi-desired-dynamics") & (graded["series"] == "PI")]
        about("PI NDI at cruise satisfies every Table 7.2 limit (1 = yes)", "7.5, Fig. 7.7", 1.0,
              float(bool(pi_rows["t72_pass"].all())), "-", tolerance=0.0, reason="a Table 7.2 limit is exceeded")
    if "do-smc-vs-smc" in set(graded["campaign"]):
        for point in FOUR_POINTS:
            about(f"DO-SMC at {point}: steady-state error within 2 %", "9.5", 2.0,
                  abs(_metric(graded, "do-smc-vs-smc", "DO-SMC", point, "steady_state_error_pct")), "%", bound="<",
                  reason="steady-state error above 2 %: slow convergence with k = 0.005")
    if "do-disturbance" in set(graded["campaign"]):
        for point in FOUR_POINTS:
            data = _result(runs, "do-disturbance", "DO-SMC", point).data
            error = data["disturbance_estimate_rad_s2"] - data["disturbance_true_rad_s2"]
            about(f"DO-SMC at {point}: steady error of the disturbance estimate below 0.05", "9.5", 0.05,
                  float(np.nanmax(np.abs(error.iloc[-500:]))), "rad/s^2", bound="<",
                  reason="estimate error above 0.05")
    if "smc-gain-cruise" in set(graded["campaign"]):
        data = _result(runs, "smc-gain-cruise", "k = 0.01", "cruise").data
        hold = (data["time_s"] > 4.0) & (data["time_s"] < 6.0)
        chatter = float(np.ptp(data["q_rad_s"][hold]) / np.deg2rad(1.0) * 100.0)
        about("SMC with the sign function, k = 0.01, at cruise: chattering below 5 % of the command", "8.2.2",
              5.0, chatter, "%", bound="<", reason="peak-to-peak q in the last 2 s of the pulse above 5 %")
    rows += _analysis_claims()
    return pd.DataFrame(rows, columns=_COLUMNS)


def _analysis_claims() -> list[dict]:
    """Claims about the design analyses behind the runs (chapters 3, 8, 9)."""
    from controllers.classical import classical_figures
    from controllers.design_model import design_model
    from controllers.do_smc import observer_modes
    from harness.flight_points import point_by_name
    from harness.linear import linearise, longitudinal_modes

    modes = longitudinal_modes(linearise(point_by_name("FC8"))[0])
    cstar = classical_figures()["cstar"]["steady_state_gain"]
    a44 = design_model("cruise").a44
    observer = observer_modes(a44, 5.0, 25.0)
    entries = [
        ("FC8 short-period damping", "3.1.2", 0.356, modes["short_period"]["zeta"], "-", 0.002, ""),
        ("FC8 short-period frequency", "3.1.2", 0.88, modes["short_period"]["omega_rad_s"], "rad/s", 0.005, ""),
        ("FC8 phugoid damping", "3.1.2", 0.0633, modes["phugoid"]["zeta"], "-", 0.001, ""),
        ("FC8 phugoid frequency", "3.1.2", 0.0782, modes["phugoid"]["omega_rad_s"], "rad/s", 0.0001,
         "g(40,000 ft) = 32.05 ft/s^2 here, 32.2 in the thesis"),
        ("C* closed-loop steady-state gain", "3.1.4", 0.6475, cstar, "-", 0.01,
         "the thesis's own (3.17) gives 0.538 at s = 0"),
        ("a44 at the cruise design point", "9.5", -0.5, a44, "1/s", 0.01, "the thesis rounds -0.553 to -0.5"),
        ("observer natural frequency, K1 = 5, K2 = 25", "9.5 (9.38)", 10.0, observer["omega_rad_s"], "rad/s", 0.1,
         "(9.33) gives sqrt(K2) = 5; the printed (9.37) doubles it"),
        ("observer damping, K1 = 5, K2 = 25", "9.5 (9.38)", 0.55, observer["zeta"], "-", 0.01, ""),
    ]
    rows = []
    for claim, section, thesis, ours, unit, tolerance, reason in entries:
        difference = ours - thesis
        rows.append({"claim": claim, "thesis_section": section, "thesis_value": thesis, "ours_value": ours,
                     "unit": unit, "difference": difference, "reason": "" if abs(difference) <= tolerance else reason})
    return rows
