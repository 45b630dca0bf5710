"""The linear loop's margins: python-control's stability margins of a law's L(s) broken at an actuator input, and
its Bode and Nichols plots (the nonlinear margins are harness.assess.margins')."""

from __future__ import annotations

import glob
import math

import numpy as np

from harness.plotting import save_figure


def linear_margins(loop) -> dict:
    """Margins of L(s) (python-control), the loop broken at the actuator input, negative feedback: the upper
    gain margin the smallest above 1 and the lower one the largest below 1 over the phase crossovers; the
    phase margin, and the delay margin (phase / frequency), at the highest gain crossover, where |L| last
    falls through 1 (lower ones sit on the phugoid's resonance, where the phase says nothing of stability)."""
    import control

    gm, pm, _, w_phase, w_gain, _ = (np.atleast_1d(x) for x in control.stability_margins(loop, returnall=True))
    upper = [g for g in gm if math.isfinite(g) and g > 1.0]
    lower = [g for g in gm if math.isfinite(g) and 0.0 < g < 1.0]
    crossover = int(np.argmax(w_gain)) if len(w_gain) else None
    phase = float(pm[crossover]) if crossover is not None and math.isfinite(pm[crossover]) else None
    frequency = float(w_gain[crossover]) if crossover is not None else None
    return {"method": "linear",
            "gain_margin_db": {"lower": 20 * math.log10(max(lower)) if lower else None,
                               "upper": 20 * math.log10(min(upper)) if upper else None},
            "phase_margin_deg": phase,
            "delay_margin_s": math.radians(phase) / frequency if phase is not None and phase > 0 and frequency else None,
            "crossover_rad_s": frequency}


def loop_figures(loop, out, stem: str, margins: dict) -> list:
    """A Bode and a Nichols plot of L(s) (python-control), as ``<stem>_bode.png`` and ``<stem>_nichols.png``,
    titled with ``margins`` (``linear_margins``: the phase margin at the highest gain crossover)."""
    import control
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from harness.outputs import file_stem, output_set

    stem = file_stem(stem)
    with output_set(out, (f"{glob.escape(stem)}_bode.png", f"{glob.escape(stem)}_nichols.png")):
        return [_loop_figure(loop, out, stem, margins, kind, plt, control) for kind in ("bode", "nichols")]


def _loop_figure(loop, out, stem: str, margins: dict, kind: str, plt, control):
    plt.figure(figsize=(8.0, 6.0))
    if kind == "bode":
        control.bode_plot(loop, np.logspace(-3, 2.5, 600), dB=True, deg=True)
    else:
        control.nichols_plot(loop, np.logspace(-3, 2.5, 600))
    figure = plt.gcf()
    gm, pm, wc = margins["gain_margin_db"]["upper"], margins["phase_margin_deg"], margins["crossover_rad_s"]
    figure.suptitle(f"L(s) of {stem.replace('_', ' ')}, broken at the actuator input\n"
                    f"gain margin {'-' if gm is None else f'{gm:+.3g} dB'}, phase margin "
                    f"{'-' if pm is None else f'{pm:.3g} deg'} at {'-' if wc is None else f'{wc:.3g} rad/s'} "
                    "(the highest gain crossover)", fontsize="medium")
    for axis in figure.axes:
        axis.set_title("")
    path = out / f"{stem}_{kind}.png"
    return save_figure(figure, path, dpi=150)
