"""An outside controller in the assessment: its campaign beside the thesis's best, its series flown in a child
process (harness.containment) so that nothing it does takes the assessment down, and where its output goes."""

from __future__ import annotations

import math
import mmap
import os
import struct

from controllers.base import Controller
from harness.assess.campaigns import (
    CAMPAIGNS, CASE_TIME_LIMIT_S, FOUR_POINTS, SERIES_GRACE_S, Campaign, Series, _s, _simulate_series,
)
from harness.errors import HarnessError
from harness.results import Result

# where outside code's output goes in an assessment (set by b747-harness assess; empty: nowhere)
OUTSIDE_LOG: list = []
# how long an outside series may go without starting a case or returning an update (assess --time-limit-s; empty:
# harness.containment.IDLE_LIMIT_S): a plug-in that blocks is stopped then, its cases controller-error
OUTSIDE_IDLE_LIMIT_S: list = []


def outside_log() -> str:
    return str(OUTSIDE_LOG[0]) if OUTSIDE_LOG else os.devnull


def add_outside_campaign(reference: str, params: dict | None = None) -> str:
    """A campaign grading an outside controller (with ``params``, as --param and --params give them) at the four
    points, q-step, beside the thesis's best (adaptive P-SMC); its name starts with 'outside:'."""
    from controllers.loading import declare

    # a broken plug-in or parameter refused now, in one sentence; one that blocks past the limit too
    declare(reference, (dict(params or {}),), time_limit_s=OUTSIDE_IDLE_LIMIT_S[0] if OUTSIDE_IDLE_LIMIT_S else None)
    name = f"outside:{reference}"
    CAMPAIGNS[name] = Campaign(
        name, "-", f"Outside controller {reference} against the thesis's best, adaptive P-SMC, q-step",
        (_s(f"{reference} (outside)", reference, "q-step", FOUR_POINTS, **(params or {})),
         _s("adaptive P-SMC (thesis's best)", "do-smc-p", "q-step", FOUR_POINTS)))
    return name


class _ProcessEnded(Controller):
    """Stands in for an outside controller whose process ended: it stops every case at the first step."""

    def __init__(self, name: str, params: dict, reason: str):
        super().__init__()
        self.name, self.params, self.reason = name, params, reason

    def update(self, t_s, state, command):
        raise RuntimeError(self.reason)


def _simulate_timed(backend, series: Series, seed: int, clock: mmap.mmap) -> list[Result]:
    """``_simulate_series`` with the flight time of each update of the controller noted in ``clock`` (shared with the
    parent) before the update runs: where the flight was when the process ended."""
    from controllers import make_controller

    controller = make_controller(series.controller, dict(series.params))
    update = controller.update

    def noted(t_s, state, command):
        clock[:8] = struct.pack("d", t_s)
        return update(t_s, state, command)

    controller.update = noted
    return _simulate_series(backend, controller, series, seed)


def run_outside_series(series: Series, backend, seed: int) -> list[Result]:
    """The series made and flown in a child process, its output to ``outside_log``; if that process dies its
    cases stop as controller-error, saying how it ended and when in the flight (the update it was in: the flight to
    then was lost with the process, so the data holds its first sample only)."""
    from controllers.loading import declare
    from harness.containment import IDLE_LIMIT_S, run_contained

    clock = mmap.mmap(-1, 8)  # shared with the child
    clock[:8] = struct.pack("d", math.nan)
    outcome = run_contained(_simulate_timed, (backend, series, seed, clock), log_path=outside_log(),
                            time_limit_s=CASE_TIME_LIMIT_S * len(series.points) + SERIES_GRACE_S,
                            idle_limit_s=OUTSIDE_IDLE_LIMIT_S[0] if OUTSIDE_IDLE_LIMIT_S else IDLE_LIMIT_S)
    if not outcome.died:
        if outcome.failure is not None:
            raise HarnessError(f"Controller '{series.controller}' failed its series: {outcome.failure}.")
        return outcome.value
    (ended_s,) = struct.unpack("d", clock[:8])
    stand_in = _ProcessEnded(declare(series.controller, ())["name"], dict(series.params), outcome.failure)
    results = _simulate_series(backend, stand_in, series, seed)
    for result in results:
        if math.isnan(ended_s):
            result.stop["reason"] = f"controller '{series.controller}': {outcome.failure} before its first update"
        else:
            result.stop.update(time_s=ended_s, reason=f"controller '{series.controller}': {outcome.failure} in its "
                                                      f"update at {ended_s:.2f} s (the flight to then lost with it)")
    return results
