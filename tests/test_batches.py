"""Heterogeneous lockstep batches: many controllers, scenarios and points on one backend batch give each
case exactly (bit for bit) the numbers of its group run alone."""

import numpy as np
import pytest

from controllers import make_controller
from controllers.base import Controller
from harness.flight_points import parse_point
from harness.plant.native import NativeBackend
from harness.runner import Group, simulate, simulate_groups
from harness.scenarios import scenario_by_name

GROUPS = [  # (controller, params, scenario, points)
    ("do-smc-p", {}, "q-step", ("climb", "approach")),
    ("ndi-lateral-p", {}, "p-step", ("cruise",)),
    ("adaptive-ndi", {"gamma": 10.0, "design_point": "0.8/40000"}, "q-step", ("0.75/40000",)),
    ("ndi-pi", {"design_point": "cruise-ch8"}, "q-step", ("cruise-ch8", "descent")),
    ("none", {}, "elevator-doublet", ("FC8",)),
]


def _groups():
    return [Group(make_controller(name, params), scenario_by_name(scenario), [parse_point(p) for p in points])
            for name, params, scenario, points in GROUPS]


def _assert_identical(batched, alone):
    assert list(batched.data.columns) == list(alone.data.columns)
    assert np.array_equal(batched.data.to_numpy(), alone.data.to_numpy(), equal_nan=True)
    assert (batched.status, batched.stop, batched.metrics, batched.envelope) == \
        (alone.status, alone.stop, alone.metrics, alone.envelope)
    assert batched.metadata["controller"] == alone.metadata["controller"]
    assert batched.metadata["scenario"] == alone.metadata["scenario"]


def test_a_mixed_batch_equals_its_groups_run_one_by_one():
    batched = simulate_groups(NativeBackend(), _groups(), duration_s=12.0)
    assert [len(results) for results in batched] == [len(points) for *_, points in GROUPS]
    for group, results in zip(_groups(), batched):
        alone = simulate(NativeBackend(), group.controller, group.scenario, group.points, duration_s=12.0)
        for from_batch, from_alone in zip(results, alone):
            _assert_identical(from_batch, from_alone)
    # every case alone too (the plant's batch against a single case)
    group = _groups()[0]
    for point, from_batch in zip(group.points, batched[0]):
        single = simulate(NativeBackend(), make_controller("do-smc-p"), group.scenario, [point], duration_s=12.0)[0]
        _assert_identical(from_batch, single)


class _Raises(Controller):
    name = "raises-at-2s"

    def update(self, t_s, state, command):
        if t_s >= 2.0:
            raise RuntimeError("broken on purpose")
        return np.zeros(state.n_cases), np.zeros(state.n_cases), np.zeros(state.n_cases)


def test_a_failing_controller_stops_only_its_own_group():
    groups = [Group(_Raises(), scenario_by_name("q-step"), [parse_point("cruise")] * 2), *_groups()[:2]]
    batched = simulate_groups(NativeBackend(), groups, duration_s=6.0)
    assert [r.status for r in batched[0]] == ["controller-error"] * 2
    assert batched[0][0].stop["time_s"] == pytest.approx(2.0)
    assert "broken on purpose" in batched[0][0].stop["reason"]
    for group, results in zip(groups[1:], batched[1:]):
        alone = simulate(NativeBackend(), group.controller, group.scenario, group.points, duration_s=6.0)
        for from_batch, from_alone in zip(results, alone):
            assert from_batch.status == "ok"
            _assert_identical(from_batch, from_alone)


def test_groups_of_different_durations_each_run_their_own():
    groups = [Group(make_controller("smc-sat"), scenario_by_name(s), [parse_point("cruise")]) for s in ("q-step", "q-pulse")]
    batched = simulate_groups(NativeBackend(), groups)
    for group, (result,) in zip(groups, batched):
        (alone,) = simulate(NativeBackend(), group.controller, group.scenario, group.points)
        assert result.data["time_s"].iloc[-1] == pytest.approx(group.scenario.duration_s)
        assert result.metadata["duration_s"] == group.scenario.duration_s
        _assert_identical(result, alone)


CAMPAIGNS_CHECKED = ("smc-p-term", "do-smc-p-term", "ndi-lateral", "adaptive-mach", "do-disturbance", "civil-turbulence")


@pytest.mark.slow
def test_the_assessment_in_batches_grades_as_series_run_one_by_one():
    from harness.assess.campaigns import CAMPAIGNS, CampaignRuns, backend_factory, run_campaigns, run_series
    from harness.assess.grading import grade

    backend = backend_factory("native")

    batched = run_campaigns(CAMPAIGNS_CHECKED, backend)
    alone = CampaignRuns()
    for name in CAMPAIGNS_CHECKED:
        for series in CAMPAIGNS[name].series:
            alone.results.setdefault(series.key(), run_series(series, backend, 0))
    assert batched.results.keys() == alone.results.keys()
    for key, results in alone.results.items():
        for from_batch, from_alone in zip(batched.results[key], results):
            _assert_identical(from_batch, from_alone)
    graded_batched, graded_alone = grade(CAMPAIGNS_CHECKED, batched), grade(CAMPAIGNS_CHECKED, alone)
    assert graded_batched.equals(graded_alone)
    assert len(graded_batched) == sum(len(s.points) for n in CAMPAIGNS_CHECKED for s in CAMPAIGNS[n].series)


@pytest.mark.parametrize("name", sorted(__import__("controllers").BUILTIN_CONTROLLERS))
def test_every_per_case_parameter_of_every_thesis_controller_gives_each_case_its_own_numbers(name):
    from controllers import BUILTIN_CONTROLLERS

    declared = BUILTIN_CONTROLLERS[name].parameters
    varied = {}
    for key, spec in declared.items():
        if not spec.per_case:
            continue
        if isinstance(spec.default, str):
            varied[key] = ["cruise", "0.7/30000"] if key == "design_point" else [spec.default, spec.default]
        else:
            varied[key] = [spec.default, spec.default * 1.1]
    scenario = scenario_by_name("p-step" if name.startswith("ndi-lateral") else "q-step", {"start_s": 0.5})
    points = [parse_point("climb"), parse_point("approach")]
    together = simulate(NativeBackend(), make_controller(name, varied), scenario, points, duration_s=3.0)
    for i, result in enumerate(together):
        alone_params = {key: values[i] for key, values in varied.items()}
        (alone,) = simulate(NativeBackend(), make_controller(name, alone_params), scenario, [points[i]], duration_s=3.0)
        _assert_identical(result, alone)
