"""An outside controller in the assessment: its campaign beside the thesis's best, its series flown in a child
process (harness.containment) so that nothing it does takes the assessment down, and where its output goes."""

from __future__ import annotations

import os

from controllers.base import Controller
from harness.assess.campaigns import (
    CAMPAIGNS, CASE_TIME_LIMIT_S, FOUR_POINTS, SERIES_GRACE_S, Campaign, Series, _s, _simulate_series,
)
from harness.errors import HarnessError
from harness.results import Result

# where outside code's output goes in an assessment (set by b747-harness assess; empty: nowhere)
OUTSIDE_LOG: list = []


def outside_log() -> str:
    return str(OUTSIDE_LOG[0]) if OUTSIDE_LOG else os.devnull


def add_outside_campaign(reference: str, params: dict | None = None) -> str:
    """A campaign grading an outside controller (with ``params``, as --param and --params give them) at the four
    points, q-step, beside the thesis's best (adaptive P-SMC); its name starts with 'outside:'."""
    from controllers.loading import declare

    declare(reference, (dict(params or {}),))  # a broken plug-in or parameter refused now, in one sentence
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


def run_outside_series(series: Series, backend, seed: int) -> list[Result]:
    """The series made and flown in a child process, its output to ``outside_log``; if that process dies its
    cases stop at once as controller-error, saying how it ended."""
    from controllers.loading import declare
    from harness.containment import run_contained

    outcome = run_contained(_simulate_series, (backend, None, series, seed), log_path=outside_log(),
                            time_limit_s=CASE_TIME_LIMIT_S * len(series.points) + SERIES_GRACE_S)
    if not outcome.died:
        if outcome.failure is not None:
            raise HarnessError(f"Controller '{series.controller}' failed its series: {outcome.failure}.")
        return outcome.value
    stand_in = _ProcessEnded(declare(series.controller, ())["name"], dict(series.params), outcome.failure)
    results = _simulate_series(backend, stand_in, series, seed)
    for result in results:
        result.stop["reason"] = f"controller '{series.controller}': {outcome.failure}"
    return results
