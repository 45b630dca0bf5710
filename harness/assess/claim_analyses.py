"""The thesis's claims about its design analyses (chapters 3 and 9: the FC8 modes, C*'s gain, a44, the observer)
beside ours, and the equation variants' lateral modes, which are no claims of the thesis (harness.assess.claims)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from harness.assess.claim_table import ClaimTable

# The FC8 modes as the thesis's own matrix (3.6) gives them, where they differ from its printed figures beyond
# their printed precision: a tolerance is never tighter than the thesis's own numbers reproduce
OWN_MATRIX = {"FC8 phugoid damping": 0.06322, "FC8 phugoid frequency": 0.07815}


def analysis_claims() -> list[dict]:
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
        ("FC8 short-period damping", "3.1.2", "0.356", modes["short_period"]["zeta"], "-", ""),
        ("FC8 short-period frequency", "3.1.2", "0.88", modes["short_period"]["omega_rad_s"], "rad/s", ""),
        ("FC8 phugoid damping", "3.1.2", "0.0633", modes["phugoid"]["zeta"], "-", ""),
        ("FC8 phugoid frequency", "3.1.2", "0.0782", modes["phugoid"]["omega_rad_s"], "rad/s",
         "g(40,000 ft) = 32.05 ft/s^2 here, 32.2 in the thesis"),
        ("C* closed-loop steady-state gain", "3.1.4", "0.6475", cstar, "-",
         "the thesis's own (3.17) gives 0.538 at s = 0"),
        ("a44 at the cruise design point", "9.5", "-0.5", a44, "1/s",
         "the thesis states -0.5 at M 0.85 / 36,000 ft and uses it ((9.38): zeta 0.55 = (5 + 0.5) / 10); the table's "
         f"derivatives there give Mq - Mwdot (Zq + U0) / (1 - Zwdot) = {a44:.3g}"),
        ("observer natural frequency, K1 = 5, K2 = 25", "9.5 (9.38)", "10", observer["omega_rad_s"], "rad/s",
         "(9.33) gives sqrt(K2) = 5; the printed (9.37) doubles it"),
        ("observer damping, K1 = 5, K2 = 25", "9.5 (9.38)", "0.55", observer["zeta"], "-",
         f"(5 - a44) / 10 with our a44 = {a44:.3g} (the row above), the thesis's -0.5"),
    ]
    table = ClaimTable(pd.DataFrame({"campaign": []}))
    table.window = "the linearised model (no window)"
    for claim, section, printed, ours, unit, reason in entries:
        if claim in OWN_MATRIX:  # the printed precision, widened to what the thesis's own matrix reproduces
            from harness.assess.claim_table import printed_tolerance

            tolerance = max(printed_tolerance(printed), abs(float(printed) - OWN_MATRIX[claim]))
            table.about(claim, section, float(printed), ours, unit, tolerance=tolerance, reason=reason,
                        rule=f"printed precision widened to +-{tolerance:.2g}: the thesis's own matrix (3.6) gives "
                             f"{OWN_MATRIX[claim]:g} for its printed {printed}")
        else:
            table.about(claim, section, printed, ours, unit, reason=reason)
    return table.rows


def equation_variant_claims() -> list[dict]:
    """The lateral modes of (6.22) as printed against the full equations (the default) at FC1-FC10.

    The thesis printed its equations, not these modes: the 'thesis' value is what its printed (6.22) gives
    on CR-2144's data, 'ours' what the full equations give, with CR-2144's own printed mode where at hand.
    """
    from harness.plant.aircraft_data import read_printed_modes
    from harness.flight_points import point_by_name
    from harness.linear import lateral_modes, linearise

    printed = read_printed_modes()
    rows = []
    for i in range(1, 11):
        condition = f"FC{i}"
        point = point_by_name(condition)
        modes = {variant: lateral_modes(linearise(point, variant)[1]) for variant in ("thesis", "full")}
        for label, unit, column, value in (
                ("Dutch roll damping", "-", "dutch_roll_zeta", lambda m: m["dutch_roll"]["zeta"]),
                ("spiral 1/T (positive: stable)", "1/s", "spiral_inverse_time_constant_1_s",
                 lambda m: -m["spiral"]["eigenvalue_1_s"])):
            source = printed.loc[condition, column] if condition in printed.index else float("nan")
            cr2144 = f"; CR-2144 prints {source:.4g}" if np.isfinite(source) else ""
            thesis, ours = value(modes["thesis"]), value(modes["full"])
            rows.append({"claim": f"{condition} {label}: (6.22) as printed against the full equations",
                         "thesis_section": "(6.21)-(6.22)", "thesis_value": thesis, "ours_value": ours, "unit": unit,
                         "difference": ours - thesis,
                         "reason": "the thesis printed its equations, not these modes: its g psi sin(theta0) side "
                                   f"force and small-angle kinematics move them{cr2144}",
                         "tolerance_rule": "none: a comparison of two equations, not a claim", "matches": "",
                         "window": "the linearised model (no window)"})
    return rows
