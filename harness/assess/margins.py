"""Stability margins of any controller, with the loop broken at one actuator's input.

Nonlinear (every controller, SMC, adaptive laws and plug-ins too): a gain factor k and a pure delay tau are
inserted between the controller and the actuator of the chosen channel (``LoopBreak``); the law flies its
rate step (q-step for the elevator, p-step for the aileron, r-step for the rudder) on the nonlinear plant,
every trial value of a round in one lockstep batch. The stability test: the run ends ``ok`` (no
divergence), over the last 10 s of the 30 s run (``TRIAL_DURATION_S``) the response stays within 5 demand
amplitudes, and its oscillation about its quadratic trend (peak-to-peak) over the last 5 s is no larger
than over the 5 s before, plus 2 % of the demand: no departure and no growing oscillation (tracking
quality is not judged: a proportional law that drifts off its demand is stable; a slow drift curving over
5 s is no oscillation). Each margin is searched outward from the
nominal loop (gain factor 1, no delay) to the far end of its range (gain factors up to 100 and down to
0.01, delays up to 3 s) in ``ROUNDS`` rounds: the first tries ``ROUND_TRIALS`` values evenly spaced
(geometrically for gains) inside the range and the far end itself, each later round as many inside the
bracket left by the last (last stable, first unstable), so the answer, the last value found stable, is
within a factor 100^(1/125) (0.32 dB) of the edge, or 3/125 s (0.024 s) for the delay; null where the
whole range is stable. All trials of a round, of every search asked for at once (``search_margins``: the
assessment's every law at the four points), fly as one lockstep batch, one controller group per law.

Linear (where the controller offers ``loop_transfer(point, channel)``, python-control's L(s) broken at the
actuator input): gain and phase margins, the crossover frequency and the delay margin phase / crossover,
from ``control.stability_margins``.

JSON: ``{"point", "controller", "channel", "method", "gain_margin_db": {"lower", "upper"},
"phase_margin_deg", "delay_margin_s", "crossover_rad_s"}``, null where a figure does not apply (a law
stable at every gain factor below 1 has no lower gain margin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from harness.backend import Backend
from harness import progress
from harness.errors import HarnessError
from harness.flight_points import FlightPoint
from harness.parallel import cores, map_forked, shares
from harness.plant.native import load_kernels
from harness.runner import Group, simulate_groups
from harness.scenarios import scenario_by_name
from harness.state import ControllerLike, Surfaces
from harness.assess.linear_margins import linear_margins, loop_figures  # noqa: F401  importable from here

CHANNELS = {"elevator": ("q-step", "q_rad_s", "q_cmd_rad_s"), "aileron": ("p-step", "p_rad_s", "p_cmd_rad_s"),
            "rudder": ("r-step", "r_rad_s", "r_cmd_rad_s")}
TRIAL_DURATION_S = 30.0  # a trial's run, the step held from 1 s; the last 10 s judged
BOUND_FACTOR = 5.0  # the response stays within this many demand amplitudes over the last 10 s
GROWTH_TOLERANCE = 0.02  # and its oscillation grows by no more than this fraction of the demand in 5 s
ROUND_TRIALS, ROUNDS = 4, 3  # trials of one margin in a round, and rounds
GAIN_LIMIT, DELAY_LIMIT_S = 100.0, 3.0
# each margin: its name, nominal end, far end and spacing (geometric for gain factors)
MARGINS = (("upper", 1.0, GAIN_LIMIT, True), ("lower", 1.0, 1.0 / GAIN_LIMIT, True), ("delay", 0.0, DELAY_LIMIT_S, False))
SHARED_TRIALS = 200  # a round of at least this many trials is dealt over the cores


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
        surfaces = list(self.inner.update(t_s, state, command))
        self.newest = (self.newest + 1) % len(self.history)
        self.history[self.newest] = surfaces[self.channel]  # broadcast: a scalar serves every case
        delayed = self.history[(self.newest - self.delay_steps) % len(self.history), self.cases]
        surfaces[self.channel] = self.gain * delayed
        return Surfaces(*surfaces)

    def signals(self) -> dict:
        return self.inner.signals()


def instability(result, channel: str) -> str | None:
    """Why the run fails the stability test of the module docstring, or None when it passes."""
    _, signal, command = CHANNELS[channel]
    # a loop that ran its duration is judged on its response even where it left the linear derivatives' range
    # (status "outside-model"; MARGINS_TEXT says so)
    if result.status not in ("ok", "outside-model"):
        return f"it stops as {result.status} at {result.stop['time_s']:.3g} s ({result.stop['reason']})"
    d = result.data
    t, y = d["time_s"].to_numpy(), d[signal].to_numpy()
    amplitude = abs(d[command].to_numpy()).max()
    end = t[-1]
    last10, last5, before5 = t >= end - 10.0, t >= end - 5.0, (t >= end - 10.0) & (t < end - 5.0)
    name = signal.split("_")[0]
    if not np.all(np.isfinite(y)):
        return f"its {name} is not finite"
    peak = np.abs(y[last10]).max() / amplitude
    if peak > BOUND_FACTOR:
        return f"its {name} reaches {peak:.3g} demand amplitudes in the last 10 s (at most {BOUND_FACTOR:g})"
    late, early = _oscillation(t[last5], y[last5]) / amplitude, _oscillation(t[before5], y[before5]) / amplitude
    if late > early + GROWTH_TOLERANCE:
        return (f"its oscillation about a quadratic trend grows from {early:.3g} to {late:.3g} demand amplitudes over the "
                f"last 10 s (by at most {GROWTH_TOLERANCE:g})")
    return None


def _oscillation(t: np.ndarray, y: np.ndarray) -> float:
    """Peak-to-peak of y about its quadratic trend over the window (the slow drift of a response as the speed
    and attitude change, curving over 5 s, is no oscillation; one of the loop's own, a period or more, is)."""
    return float(np.ptp(y - np.polyval(np.polyfit(t, y, 2), t)))


@dataclass(frozen=True)
class Search:
    """One controller's margins at one point, the loop broken at one channel. ``law`` names what the
    controller is (its name and parameters): the searches of one law fly as one controller group."""

    law: str
    make_controller: Callable[[], ControllerLike]
    point: FlightPoint
    channel: str
    scales: tuple = ()  # (derivative, scale factor) pairs the plant flies this search with (clearance)


class _Bracket:
    """One margin of one search: the last value found stable and the first found unstable, from the
    nominal end (gain 1, no delay) out to the far end of the range."""

    def __init__(self, nominal: float, far: float, geometric: bool):
        self.stable, self.unstable, self.far, self.geometric, self.rounds = nominal, None, far, geometric, 0

    def trials(self) -> np.ndarray:
        """This round's values, ordered outward: ROUND_TRIALS inside the bracket, and the far end in the first
        round; none once the first round found the whole range stable."""
        if self.rounds and self.unstable is None:
            return np.array([])
        space = np.geomspace if self.geometric else np.linspace
        inside = space(self.stable, self.far if self.unstable is None else self.unstable, ROUND_TRIALS + 2)[1:-1]
        return inside if self.rounds else np.append(inside, self.far)

    def update(self, values: np.ndarray, reasons) -> None:
        for value, reason in zip(values, reasons):
            if reason is not None:
                self.unstable = float(value)
                break
            self.stable = float(value)
        self.rounds += 1

    @property
    def margin(self) -> float | None:
        return self.stable if self.unstable is not None else None  # stable over the whole range: none within it


def _trial_verdicts(jobs, make_backend: Callable[[], Backend]) -> list[list[str | None]]:
    """Why each trial of each job (search, gain factors, delays) is unstable (None: stable): the jobs of one law
    one controller group, all groups one lockstep batch, dealt over the cores when it is large."""
    laws: dict[str, list[int]] = {}
    for index, (search, _, _) in enumerate(jobs):
        laws.setdefault(search.law, []).append(index)

    def run(share: list[list[int]]) -> list[list[str | None]]:
        groups = []
        for indices in share:
            first = jobs[indices[0]][0]
            gains = np.concatenate([jobs[i][1] for i in indices])
            delays = np.concatenate([jobs[i][2] for i in indices])
            points = [jobs[i][0].point for i in indices for _ in jobs[i][1]]
            breaker = LoopBreak(first.make_controller(), first.channel, gains, delays)
            groups.append(Group(breaker, scenario_by_name(CHANNELS[first.channel][0]), points))
        signals = tuple(CHANNELS[jobs[indices[0]][0].channel][1] for indices in share)
        backend = make_backend()
        if any(jobs[i][0].scales for indices in share for i in indices):  # each case's own derivatives
            from harness.plant.aircraft_data import TABLE_QUANTITIES

            cases = [jobs[i][0].scales for indices in share for i in indices for _ in jobs[i][1]]
            scales = np.ones((len(TABLE_QUANTITIES), len(cases)))
            for j, pairs in enumerate(cases):
                for name, factor in pairs:
                    scales[TABLE_QUANTITIES.index(name), j] = factor
            backend = make_backend(derivative_scales=scales)
        verdicts = []
        for indices, results in zip(share, simulate_groups(backend, groups, TRIAL_DURATION_S, fields=signals)):
            channel = jobs[indices[0]][0].channel
            verdicts += [[instability(r, channel) for r in results]]
        return verdicts

    groups = list(laws.values())
    n_cases = sum(len(job[1]) for job in jobs)
    load_kernels()  # once here rather than in every forked share
    dealt = map_forked(run, shares(groups, cores() if n_cases >= SHARED_TRIALS else 1))
    by_law = [verdicts for share in dealt for verdicts in share]
    answers: list[list[str | None]] = [[] for _ in jobs]
    for indices, verdicts in zip(groups, by_law):
        start = 0
        for i in indices:
            answers[i] = verdicts[start:start + len(jobs[i][1])]
            start += len(jobs[i][1])
    return answers


def search_margins(searches: list[Search], make_backend: Callable[[], Backend], flown: list | None = None
                   ) -> list[dict | str]:
    """The nonlinear margins of every search, all searches' trials of a round in one batch: per search the
    figures of ``nonlinear_margins``, or why it has none: how its unaltered loop fails the stability test.
    ``flown``, when given, gets each round's number of closed-loop runs appended. A search with ``scales``
    flies its plant so scaled: ``make_backend`` then takes ``derivative_scales``."""
    brackets = [{name: _Bracket(nominal, far, geometric) for name, nominal, far, geometric in MARGINS}
                for _ in searches]
    nominal: list[str | None] = [None] * len(searches)  # why the unaltered loop fails the test
    for round_number in range(ROUNDS):
        jobs, owners = [], []  # (search, gains, delays); (search index, its bracket, the values tried: None nominal)
        for i, (search, margins) in enumerate(zip(searches, brackets)):
            if nominal[i] is not None:
                continue
            if round_number == 0:
                jobs.append((search, np.ones(1), np.zeros(1)))
                owners.append((i, None, None))
            for name, bracket in margins.items():
                values = bracket.trials()
                if len(values):
                    delay = name == "delay"
                    jobs.append((search, np.ones(len(values)) if delay else values,
                                 values if delay else np.zeros(len(values))))
                    owners.append((i, bracket, values))
        if not jobs:
            break
        verdicts = _trial_verdicts(jobs, make_backend)
        if flown is not None:
            flown.append(sum(len(job[1]) for job in jobs))
        progress.advance(1.0, f"margin search: round {round_number + 1} of {ROUNDS}, {len(jobs)} trial batches")
        for (i, bracket, values), reasons in zip(owners, verdicts):
            if bracket is None:
                nominal[i] = reasons[0]
            else:
                bracket.update(values, reasons)
    answers: list[dict | str] = []
    for margins, reason in zip(brackets, nominal):
        if reason is not None:
            answers.append(reason)
            continue
        upper, lower = margins["upper"].margin, margins["lower"].margin
        answers.append({"method": "nonlinear", "gain_margin_db": {
            "lower": None if lower is None else 20 * math.log10(lower),
            "upper": None if upper is None else 20 * math.log10(upper)},
            "phase_margin_deg": None, "delay_margin_s": margins["delay"].margin, "crossover_rad_s": None})
    return answers


def nonlinear_margins(make_controller, make_backend, point: FlightPoint, channel: str) -> dict:
    """Gain factors (below and above 1) and the delay at which the law still passes the stability test."""
    if channel not in CHANNELS:
        raise HarnessError(f"Channel '{channel}' is not accepted; accepted: {', '.join(CHANNELS)}.")
    name = make_controller().name
    (answer,) = search_margins([Search(name, make_controller, point, channel)], make_backend)
    if isinstance(answer, str):
        raise HarnessError(f"Controller '{name}' does not pass the stability test on its {CHANNELS[channel][0]} at "
                           f"{point.label} even unaltered: {answer}; it has no margins to find.")
    return answer


OUTSIDE_TIME_LIMIT_S = 600.0  # wall time an outside controller's margin searches may take in their process


def margins_table(make_backend: Callable[[], Backend], points: list[FlightPoint],
                  controllers: list[str] | None = None, params: dict | None = None) -> pd.DataFrame:
    """The nonlinear margins of each controller (its default parameters) at each point, the loop broken at
    the actuator of the law's own command (elevator for a pitch law, aileron for a lateral one): one row per
    law and point, and the reason where a law has none. ``controllers`` defaults to every built-in law with a
    command of its own, all searched at once; an outside controller (a reference as ``assess --controller``
    takes it, its row named as the scorecard names it) is searched in a child process of its own (harness.containment),
    so that nothing it does can take the assessment down."""
    from controllers import BUILTIN_CONTROLLERS, make_controller
    from controllers.loading import declare
    from harness.assess.outside import outside_log
    from harness.assess.scorecard import series_name
    from harness.containment import run_contained

    channel_of = {scenario: channel for channel, (scenario, _, _) in CHANNELS.items()}
    if controllers is None:
        controllers = [name for name, cls in BUILTIN_CONTROLLERS.items() if cls.scenario in channel_of]
    outside = [name for name in controllers if name not in BUILTIN_CONTROLLERS]
    params = params or {}  # controller -> its parameters (assess --param, --params), else its defaults
    searches = {name: [Search(series_name(name, ()), lambda name=name: make_controller(name, params.get(name)), point,
                              channel_of.get(declare(name, ())["scenario"], "elevator"))
                       for point in points] for name in controllers}

    builtin = iter(unaltered_notes(search_margins([s for name in controllers if name not in outside for s in searches[name]],
                                        make_backend)))
    rows = []
    for name in controllers:
        if name in outside:
            outcome = run_contained(search_margins, (searches[name], make_backend), OUTSIDE_TIME_LIMIT_S, daemon=False,
                                    log_path=outside_log())
            answers = (unaltered_notes(outcome.value) if outcome.failure is None
                       else [f"its search failed: {outcome.failure}"] * len(points))
        else:
            answers = [next(builtin) for _ in searches[name]]
        for search, answer in zip(searches[name], answers):
            rows.append({"channel": search.channel, **margin_row(search.law, search.point.label, answer)})
    return pd.DataFrame(rows)[["controller", "channel", "point", "gain_margin_lower_db", "gain_margin_upper_db",
                               "delay_margin_s", "note"]]


def unaltered_notes(answers: list) -> list:
    """search_margins' answers with each failure said as the unaltered loop's: figures, or why there are none."""
    return [a if isinstance(a, dict) else f"unaltered, {a}" for a in answers]


def margin_row(controller: str, point_label: str, answer) -> dict:
    """One margin search's answer as a row of margins_table (what harness.assess.point_grading.margins_verdicts
    grades): its figures, or, for a note, none and the note."""
    figures = answer if isinstance(answer, dict) else {"gain_margin_db": {}}
    return {"controller": controller, "point": point_label,
            "gain_margin_lower_db": figures["gain_margin_db"].get("lower"),
            "gain_margin_upper_db": figures["gain_margin_db"].get("upper"),
            "delay_margin_s": figures.get("delay_margin_s"), "note": "" if isinstance(answer, dict) else answer}


# a failure's note (instability's reasons, margins_table's) as the table's cell says it, first match
_FAILURE_TAGS = (("search failed", "its search failed"), ("stops as diverged", "diverges"), ("stops as", "stops early"),
                 ("not finite", "not finite"), ("demand amplitudes in the last", f"leaves {BOUND_FACTOR:g}x the demand"),
                 ("oscillation", "growing oscillation"), ("", "fails the test"))


SEARCH_RANGE_DB = 20 * math.log10(GAIN_LIMIT)
DELAY_RESOLUTION_S = DELAY_LIMIT_S / (ROUND_TRIALS + 1) ** ROUNDS  # the finest delay step the search takes


def margin_text(value, kind: str) -> str:
    """One margin as every output writes it (the CLI, the report, margins.csv's text): a number, or, where the
    whole searched range holds (the JSON's null), '<-40' / '>+40' dB or '>3' s, beyond the search range. ``kind``:
    "lower" or "upper" (dB) or "delay" (s). A delay at the search's resolution says so: the first delay tried
    already failed."""
    missing = value is None or (isinstance(value, float) and math.isnan(value))
    if kind == "delay":
        if missing:
            return f">{DELAY_LIMIT_S:g}"
        return f"<={DELAY_RESOLUTION_S:.2g} (the resolution)" if value <= DELAY_RESOLUTION_S * 1.0001 else f"{value:.2g}"
    if missing:
        return f"<{-SEARCH_RANGE_DB:+.3g}" if kind == "lower" else f">{SEARCH_RANGE_DB:+.3g}"
    return f"{value:+.3g}"


def margin_cell(row) -> str:
    """A margins_table row as the report's table shows it: gain margins below and above 1 and the delay margin
    (``margin_text``); the law's failure where it has none."""
    if row["note"]:
        return "no margins: " + next(tag for phrase, tag in _FAILURE_TAGS if phrase in row["note"])
    lower, upper, delay = row["gain_margin_lower_db"], row["gain_margin_upper_db"], row["delay_margin_s"]
    return (f"GM {margin_text(lower, 'lower')}/{margin_text(upper, 'upper')} dB, "
            f"DM {margin_text(delay, 'delay')} s")


MARGINS_TEXT = ("Nonlinear stability margins of each law in the table (its default parameters) at Table 7.3's points, the "
                "loop broken at the actuator of the law's own command (elevator for a pitch law on its q-step, aileron "
                "for a lateral one on its p-step), on the native plant: GM the gain factors below and above 1 (dB), "
                "DM the pure delay (s), at which the run still passes the stability test: it ends without divergence, "
                f"its response stays within {BOUND_FACTOR:g} demand amplitudes over the last 10 s of a "
                f"{TRIAL_DURATION_S:g} s run (the step held from 1 s), and its oscillation about a quadratic trend "
                f"over the last 5 s is no larger than over the 5 s before, plus {GROWTH_TOLERANCE:g} of the demand. "
                f"Searched out to gain factors of 1/{GAIN_LIMIT:g} and "
                f"{GAIN_LIMIT:g} and {DELAY_LIMIT_S:g} s ('<', '>': stable over the whole range), to "
                f"{20 * math.log10(GAIN_LIMIT) / (ROUND_TRIALS + 1) ** ROUNDS:.2g} dB and "
                f"{DELAY_LIMIT_S / (ROUND_TRIALS + 1) ** ROUNDS:.2g} s (harness/assess/margins.py); "
                "margins.csv holds the figures and each failure's "
                "reason. These are margins of the manoeuvre, not only of the small-signal loop: held 29 s, the step "
                "takes the aircraft far from trim (about +30 deg of pitch on the q-step; on the p-step the "
                "aileron-only lateral laws build sideslip until the aileron saturates), so a law near the end of its "
                "authority shows a small margin or none. A run that leaves the derivative model's validity (alpha more "
                "than 10 deg from trim, status outside-model) is still judged on its response: these margins are of "
                "the model as flown, beyond the range where its linear derivatives describe a 747.")
