"""Sweep benchmarks, as figures and ratios measured in the same run.

    python benchmarks/sweep.py [--json]

- sweep_native_batch_aircraft_steps_per_s: one work unit of 1,000 closed-loop cases (do-smc-p, the
  thesis's adaptive P-SMC, q-step, 30 s) on the native plant, aircraft-steps per second;
- jsbsim_vs_native_per_case_ratio: JSBSim's time per case (4 cases of the same) over the native batch's;
- pool_2_vs_1_workers_speedup: the same 64-case sweep with 2 workers and with 1;
- dask_vs_pool_ratio: that sweep on a Dask LocalCluster (2 workers) over the process pool (2 workers);
- sweep_100k_peak_rss_mb: peak resident memory of a 100,000-case sweep (1 s cases, 2 workers; the
  parent and its workers), which is bounded by the units in flight, not by the number of cases.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.sweep.run import run_sweep, run_unit, work_units  # noqa: E402
from harness.sweep.spec import parse_spec  # noqa: E402
from output import print_figures  # noqa: E402  benchmarks/output.py


def _spec(cases_mach, samples, duration_s, batch_size, backend="native"):
    return parse_spec({
        "sweep": {"name": "bench", "duration_s": duration_s, "batch_size": batch_size, "backends": [backend],
                  "scenarios": ["q-step"]},
        "controllers": [{"name": "do-smc-p"}],
        "points": {"mach": cases_mach, "altitude_ft": [20000.0, 30000.0]},
        "uncertainty": {"samples": samples, **({"derivatives": {"Mde": 0.2, "Mq": 0.2}} if backend == "native" else {})},
    }, text=f"bench {cases_mach} {samples} {duration_s} {batch_size} {backend}")


def _timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def sweep_figures() -> dict[str, float]:
    figures = {}

    batch = _spec([0.5, 0.6, 0.7, 0.8, 0.9], 100, 30.0, 1000)
    (_, unit), = list(work_units(batch))
    native_s = _timed(lambda: run_unit(unit))
    figures["sweep_native_batch_aircraft_steps_per_s"] = len(unit) * 3000 / native_s
    jsbsim_unit = next(iter(work_units(_spec([0.6, 0.8], 1, 30.0, 4, backend="jsbsim"))))[1]
    jsbsim_s = _timed(lambda: run_unit(jsbsim_unit))
    figures["jsbsim_vs_native_per_case_ratio"] = (jsbsim_s / len(jsbsim_unit)) / (native_s / len(unit))

    sweep = _spec([0.5, 0.6, 0.7, 0.8], 8, 10.0, 8)
    with tempfile.TemporaryDirectory() as out:
        one = _timed(lambda: run_sweep(sweep, Path(out) / "one", 1, quiet=True))
        two = _timed(lambda: run_sweep(sweep, Path(out) / "two", 2, quiet=True))
        dask = _timed(lambda: run_sweep(sweep, Path(out) / "dask", 2, "local", quiet=True))
    figures["pool_2_vs_1_workers_speedup"] = one / two
    figures["dask_vs_pool_ratio"] = dask / two

    big = _spec([0.5, 0.6, 0.7, 0.8, 0.9], 10_000, 1.0, 1000)
    with tempfile.TemporaryDirectory() as out:
        figures["sweep_100k_cases_s"] = _timed(lambda: run_sweep(big, Path(out), 2, quiet=True))
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss + resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    figures["sweep_100k_peak_rss_mb"] = peak_kb / 1024
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    figures = sweep_figures()
    print_figures(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
