"""Stability margins of any controller, with the loop broken at one actuator's input.

Nonlinear (every controller, SMC, adaptive laws and plug-ins too): a gain factor k and a pure delay tau are
inserted between the controller and the actuator of the chosen channel (``LoopBreak``); the law flies its
rate step (q-step for the elevator, p-step for the aileron, r-step for the rudder) on the nonlinear plant,
every trial value of a round in one lockstep batch. The stability test: the run ends ``ok`` (no
divergence), over the last 10 s of the 30 s run the response stays within 5 demand amplitudes, and its
oscillation about its straight-line trend (peak-to-peak) over the last 5 s is no larger than over the 5 s
before, plus 2 % of the demand: no departure and no growing oscillation (tracking quality is not judged:
a proportional law that drifts off its demand is stable). Each margin is bracketed on a grid
(gain factors 1.25^i up to 100 and down to 0.01, delays in steps of 0.05 s up to 3 s) and bisected in
rounds of ``ROUND_TRIALS`` values; the answer is the last value found stable.

Linear (where the controller offers ``loop_transfer(point, channel)``, python-control's L(s) broken at the
actuator input): gain and phase margins, the crossover frequency and the delay margin phase / crossover,
from ``control.stability_margins``.

JSON: ``{"point", "controller", "channel", "method", "gain_margin_db": {"lower", "upper"},
"phase_margin_deg", "delay_margin_s", "crossover_rad_s"}``, null where a figure does not apply (a law
stable at every gain factor below 1 has no lower gain margin).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from harness.backend import Backend
from harness.errors import HarnessError
from harness.flight_points import FlightPoint
from harness.runner import simulate
from harness.scenarios import scenario_by_name
from harness.state import ControllerLike, Surfaces

CHANNELS = {"elevator": ("q-step", "q_rad_s", "q_cmd_rad_s"), "aileron": ("p-step", "p_rad_s", "p_cmd_rad_s"),
            "rudder": ("r-step", "r_rad_s", "r_cmd_rad_s")}
ROUND_TRIALS = 8
BOUND_FACTOR = 5.0  # the response stays within this many demand amplitudes over the last 10 s
GROWTH_TOLERANCE = 0.02  # and its oscillation grows by no more than this fraction of the demand in 5 s
ROUNDS = 3
GAIN_GRID = 1.25 ** np.arange(1, 22)  # up to 108
DELAY_GRID_S = np.arange(1, 61) * 0.05  # up to 3 s


class LoopBreak:
    """A controller with a gain factor and a pure delay (both one value per case) at one actuator's input."""

    def __init__(self, inner: ControllerLike, channel: str, gain, delay_s):
        self.inner, self.channel = inner, list(CHANNELS).index(channel)
        self.gain, self.delay_s = np.asarray(gain, float), np.asarray(delay_s, float)
        self.name, self.params = inner.name, inner.params

    def reset(self, state, dt_s: float) -> None:
        self.inner.reset(state, dt_s)
        self.delay_steps = np.rint(self.delay_s / dt_s).astype(int)
        self.history = np.zeros((int(self.delay_steps.max()) + 1, state.n_cases))  # a ring of past commands
        self.newest = 0
        self.cases = np.arange(state.n_cases)

    def update(self, t_s, state, command) -> Surfaces:
        surfaces = [np.array(s, dtype=float) for s in Surfaces(*self.inner.update(t_s, state, command)).for_cases(
            state.n_cases)]
        self.newest = (self.newest + 1) % len(self.history)
        self.history[self.newest] = surfaces[self.channel]
        delayed = self.history[(self.newest - self.delay_steps) % len(self.history), self.cases]
        surfaces[self.channel] = self.gain * delayed
        return Surfaces(*surfaces)

    def signals(self) -> dict:
        return self.inner.signals()


def stable(result, channel: str) -> bool:
    """The stability test of the module docstring."""
    _, signal, command = CHANNELS[channel]
    if result.status != "ok":
        return False
    d = result.data
    t, y = d["time_s"].to_numpy(), d[signal].to_numpy()
    amplitude = abs(d[command].to_numpy()).max()
    end = t[-1]
    last10, last5, before5 = t >= end - 10.0, t >= end - 5.0, (t >= end - 10.0) & (t < end - 5.0)
    if not np.all(np.isfinite(y)) or np.abs(y[last10]).max() > BOUND_FACTOR * amplitude:
        return False
    return _oscillation(t[last5], y[last5]) <= _oscillation(t[before5], y[before5]) + GROWTH_TOLERANCE * amplitude


def _oscillation(t: np.ndarray, y: np.ndarray) -> float:
    """Peak-to-peak of y about its straight-line trend (the slow phugoid drift is no oscillation)."""
    return float(np.ptp(y - np.polyval(np.polyfit(t, y, 1), t)))


def _trials(make_controller: Callable[[], ControllerLike], make_backend: Callable[[], Backend], point: FlightPoint,
            channel: str, gains, delays_s) -> list[bool]:
    """Stability of one batch of trials (gain factor, delay) at the point."""
    scenario = scenario_by_name(CHANNELS[channel][0])
    breaker = LoopBreak(make_controller(), channel, gains, delays_s)
    results = simulate(make_backend(), breaker, scenario, [point] * len(gains))
    return [stable(r, channel) for r in results]


def _edge(values: np.ndarray, verdicts: list[bool]) -> tuple[float, float] | None:
    """(last stable, first unstable) along the grid from the nominal end, None if all are stable."""
    for i, ok in enumerate(verdicts):
        if not ok:
            return (values[i - 1] if i else None), values[i]
    return None


def _bisect(evaluate: Callable[[np.ndarray], list[bool]], stable_value: float, unstable_value: float,
            geometric: bool) -> float:
    """Refine the stable end of [stable, unstable] in ROUNDS rounds of ROUND_TRIALS trials each."""
    low, high = stable_value, unstable_value
    for _ in range(ROUNDS):
        if geometric:
            values = np.geomspace(low, high, ROUND_TRIALS + 2)[1:-1]
        else:
            values = np.linspace(low, high, ROUND_TRIALS + 2)[1:-1]
        verdicts = evaluate(values)
        edge = _edge(values, verdicts)
        if edge is None:
            low = values[-1]
        else:
            low, high = (low if edge[0] is None else edge[0]), edge[1]
    return float(low)


def nonlinear_margins(make_controller, make_backend, point: FlightPoint, channel: str) -> dict:
    """Gain factors (below and above 1) and the delay at which the law still passes the stability test."""
    if channel not in CHANNELS:
        raise HarnessError(f"Channel '{channel}' is not accepted; accepted: {', '.join(CHANNELS)}.")
    if not _trials(make_controller, make_backend, point, channel, [1.0], [0.0])[0]:
        raise HarnessError(f"Controller '{make_controller().name}' does not pass the stability test on its "
                           f"{CHANNELS[channel][0]} at {point.label} even unaltered; it has no margins to find.")

    def gains(values):
        return _trials(make_controller, make_backend, point, channel, values, np.zeros(len(values)))

    def delays(values):
        return _trials(make_controller, make_backend, point, channel, np.ones(len(values)), values)

    figures = {}
    for name, grid, evaluate, geometric in (("upper", GAIN_GRID, gains, True), ("lower", 1.0 / GAIN_GRID, gains, True),
                                            ("delay", DELAY_GRID_S, delays, False)):
        edge = _edge(grid, evaluate(grid))
        if edge is None:
            figures[name] = None  # stable over the whole grid: no margin within it
            continue
        start = (1.0 if name != "delay" else 0.0) if edge[0] is None else edge[0]
        figures[name] = _bisect(evaluate, start, edge[1], geometric)
    return {"method": "nonlinear", "gain_margin_db": {
        "lower": None if figures["lower"] is None else 20 * math.log10(figures["lower"]),
        "upper": None if figures["upper"] is None else 20 * math.log10(figures["upper"])},
        "phase_margin_deg": None, "delay_margin_s": figures["delay"], "crossover_rad_s": None}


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

    from harness.errors import HarnessError

    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HarnessError(f"Cannot create output folder {out}: {exc.strerror}.") from None
    written = []
    for kind in ("bode", "nichols"):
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
        figure.savefig(path, dpi=150)
        plt.close(figure)
        written.append(path)
    return written
