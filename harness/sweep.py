"""Run a sweep: cases grouped into work units (vectorised batches), executed serially, on a local
process pool (the default) or on a Dask cluster, stored as they finish, resumable.

A work unit is up to ``batch_size`` consecutive cases with the same batch key (same backend,
controller and parameters, scenario, turbulence). Native units run as one vectorised batch; JSBSim
units run one FDM per case. The units depend only on the spec, so every executor computes the same
numbers. A unit whose worker dies is retried once, then its cases are recorded as failed; a unit that
raises records its cases as failed with the reason; the sweep goes on.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import multiprocessing
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import pandas as pd

from harness.aircraft_data import TABLE_QUANTITIES
from harness.metrics import METRIC_KEYS
from harness.progress import show
from harness.sweep_spec import Case, SweepSpec
from harness.sweep_store import ResultStore

WORKER_LOST = "worker lost twice"


def work_units(spec: SweepSpec, skip: set[str] = frozenset()) -> Iterator[tuple[str, list[Case]]]:
    """(unit key, cases) in spec order, lazily; cases already done are left out."""
    size = spec.batch_size if "jsbsim" not in spec.backends else min(spec.batch_size, 50)
    for _, group in itertools.groupby(spec.cases(), key=Case.batch_key):
        while True:
            chunk = list(itertools.islice(group, size))
            if not chunk:
                break
            unit_key = hashlib.sha256("".join(c.key() for c in chunk).encode()).hexdigest()[:24]
            pending = [c for c in chunk if c.key() not in skip]
            if pending:
                yield unit_key, chunk


def _record(case: Case, status: str, reason: str | None, metrics: dict) -> dict:
    row = {"key": case.key(), **{k: v for k, v in asdict(case).items() if k not in ("params", "scales",
                                                                                    "sensor_noise")}}
    row["params"] = repr(dict(case.params))
    row["scales"] = repr(dict(case.scales))
    row["status"], row["reason"] = status, reason
    row.update({k: metrics.get(k) for k in METRIC_KEYS})
    row["short_period_level"] = metrics.get("short_period_level")
    return row


def run_unit(cases: list[Case], levels: bool = False, histories: bool = False, time_limit_s: float = 300.0):
    """Run one work unit: (records, histories or None). Exceptions become failed records."""
    try:
        return _run_unit(cases, levels, histories, time_limit_s)
    except Exception as exc:  # a controller or backend failure fails this unit's cases, not the sweep
        reason = f"{type(exc).__name__}: {exc}"
        return [_record(c, "failed", reason, {}) for c in cases], None


def _run_unit(cases, levels, histories, time_limit_s):
    from controllers import make_controller
    from harness.flight_points import FlightPoint
    from harness.runner import simulate
    from harness.scenarios import scenario_by_name

    first = cases[0]
    points = [FlightPoint(c.mach, c.altitude_ft, c.point) for c in cases]
    seeds = [c.seed for c in cases]
    if first.backend == "native":
        from harness.native import NativeBackend
        from harness.turbulence import DrydenTurbulence

        scales = None
        if any(c.scales for c in cases):
            scales = np.ones((len(TABLE_QUANTITIES), len(cases)))
            for i, case in enumerate(cases):
                for name, factor in case.scales:
                    scales[TABLE_QUANTITIES.index(name), i] = factor
        turbulence = DrydenTurbulence("moderate", case_seeds=seeds) if first.turbulence == "moderate" else None
        backend = NativeBackend(dt_s=first.dt_s, turbulence=turbulence, derivative_scales=scales)
    else:
        from harness.jsbsim_backend import JSBSimBackend

        backend = JSBSimBackend(dt_s=first.dt_s, turbulence_seed=first.seed if first.turbulence == "moderate" else None)
    controller = make_controller(first.controller, dict(first.params))
    scenario = scenario_by_name(first.scenario)
    results = simulate(backend, controller, scenario, points, first.duration_s,
                       sensor_noise=dict(first.sensor_noise) or None, noise_seeds=seeds,
                       fields=None if histories else ("q_rad_s", "p_rad_s", "r_rad_s"),
                       time_limit_s=time_limit_s * len(cases))
    records, frames = [], []
    for case, result in zip(cases, results):
        metrics = dict(result.metrics)
        if levels and case.scenario == "q-step" and result.status == "ok":
            metrics["short_period_level"] = _level(case, result)
        # a plug-in that raises, returns the wrong shape or blocks fails its case (the runner says how)
        status = "failed" if result.status in ("controller-error", "timeout") else result.status
        records.append(_record(case, status, result.stop["reason"] if result.stop else None, metrics))
        if histories:
            frame = result.data.copy()
            frame.insert(0, "key", case.key())
            frames.append(frame)
    return records, (pd.concat(frames, ignore_index=True) if frames else None)


def _level(case: Case, result) -> int | None:
    from harness.assessment import equivalent_system_grade
    from harness.flight_points import FlightPoint
    from harness.scenarios import scenario_by_name

    scenario = scenario_by_name(case.scenario)
    start, end = scenario.metric_window_s(case.duration_s)
    d = result.data
    inside = (d["time_s"] >= start) & (d["time_s"] <= end)
    grade = equivalent_system_grade(d["time_s"][inside].to_numpy(), d["q_rad_s"][inside].to_numpy(),
                                    scenario.amplitude_rad(), FlightPoint(case.mach, case.altitude_ft, case.point),
                                    case.point)
    return grade.get("short_period_level")


class Progress:
    """Cases done and failed, rate and time left, on one line of stderr."""

    def __init__(self, total: int, already: int, quiet: bool):
        self.total, self.done, self.failed, self.quiet = total, already, 0, quiet
        self.start, self.started_with = time.perf_counter(), already

    def update(self, records: list[dict]) -> None:
        self.done += len(records)
        self.failed += sum(r["status"] == "failed" for r in records)
        if self.quiet:
            return
        elapsed = time.perf_counter() - self.start
        rate = (self.done - self.started_with) / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        show(self.done, self.total, f"cases, {self.failed} failed, {rate:.1f} cases/s, {left:.0f} s left   ")


def run_sweep(spec: SweepSpec, out: Path, workers: int = 1, scheduler: str | None = None, quiet: bool = False,
              report: Callable = print) -> pd.DataFrame:
    """Run what is missing from the store at ``out`` and return all results."""
    store = ResultStore(out, spec.text)
    done = store.done_keys(report)
    progress = Progress(spec.n_cases, len(done), quiet)
    units = work_units(spec, done)

    def store_unit(unit_key, outcome):
        records, histories = outcome
        store.write(unit_key, records, histories)
        progress.update(records)

    if scheduler is not None:
        _run_dask(units, spec, scheduler, workers, store_unit)
    elif workers <= 1:
        for unit_key, cases in units:
            store_unit(unit_key, run_unit(cases, spec.levels, spec.histories, spec.time_limit_s))
    else:
        _run_pool(units, spec, workers, store_unit)
    return store.results()


def _run_pool(units, spec: SweepSpec, workers: int, store_unit) -> None:
    """A bounded number of units in flight (an enormous spec streams). When a worker dies every unit in
    flight is lost with the pool; lost units are then retried one at a time, so that a unit which kills
    its worker again, alone, is known to be the cause: it is recorded as failed after that second loss."""
    losses: dict[str, int] = {}
    retry: list = []
    # fork: workers start at once and see the controllers registered in this process
    context = multiprocessing.get_context("fork")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context)
    in_flight: dict = {}
    try:
        while True:
            capacity = 1 if retry else 2 * workers
            while len(in_flight) < capacity:
                unit = retry.pop(0) if retry else next(units, None)
                if unit is None:
                    break
                in_flight[pool.submit(run_unit, unit[1], spec.levels, spec.histories, spec.time_limit_s)] = unit
            if not in_flight:
                return
            alone = len(in_flight) == 1
            finished, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            lost = []
            for future in finished:
                unit = in_flight.pop(future)
                try:
                    store_unit(unit[0], future.result())
                except BrokenProcessPool:
                    lost.append(unit)
            if lost:
                lost += list(in_flight.values())  # the pool took every unit in flight with it
                in_flight.clear()
                for unit_key, cases in lost:
                    losses[unit_key] = losses.get(unit_key, 0) + 1
                    if alone and losses[unit_key] >= 2:
                        store_unit(unit_key, ([_record(c, "failed", WORKER_LOST, {}) for c in cases], None))
                    else:
                        retry.append((unit_key, cases))
                pool.shutdown(wait=False, cancel_futures=True)
                pool = ProcessPoolExecutor(max_workers=workers, mp_context=context)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_dask(units, spec: SweepSpec, scheduler: str, workers: int, store_unit) -> None:
    from distributed import Client, LocalCluster, as_completed

    cluster = LocalCluster(n_workers=max(workers, 1), threads_per_worker=1, processes=True,
                           dashboard_address=None) if scheduler == "local" else None
    client = Client(cluster if cluster is not None else scheduler)
    try:
        in_flight = {}
        queue = as_completed()
        for unit_key, cases in itertools.islice(units, 2 * max(workers, 1)):
            future = client.submit(run_unit, cases, spec.levels, spec.histories, spec.time_limit_s, pure=False, retries=1)
            in_flight[future.key] = (unit_key, cases)
            queue.add(future)
        for future in queue:
            unit_key, cases = in_flight.pop(future.key)
            try:
                store_unit(unit_key, future.result())
            except Exception as exc:  # KilledWorker after the retry, or a lost connection
                store_unit(unit_key, ([_record(c, "failed", f"{WORKER_LOST}: {exc}", {}) for c in cases], None))
            nxt = next(units, None)
            if nxt is not None:
                new = client.submit(run_unit, nxt[1], spec.levels, spec.histories, spec.time_limit_s, pure=False, retries=1)
                in_flight[new.key] = nxt
                queue.add(new)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
