"""b747-harness sweep: envelope sweeps and Monte Carlo from a TOML spec."""

from __future__ import annotations

from pathlib import Path

from harness.cli.numbers import integer
from harness.errors import HarnessError
from harness.console import say
from harness.outputs import CSV_FLOAT_FORMAT, output_set, whole


def cmd_sweep(args) -> int:
    import os

    from harness.assess.report import markdown_table
    from harness.sweep.run import run_sweep
    from harness.sweep.spec import load_spec
    from harness.sweep.summary import envelope_maps, summary_table, worst_cases

    spec = load_spec(Path(args.spec))
    out = Path(args.out or f"sweep-{spec.name}")
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise HarnessError(f"--workers {workers} is not accepted; use 1 or more.")
    if out.exists() and not args.resume and any((out / "parts").glob("*.parquet")):
        say(f"{out} exists: resuming (only missing cases run)", err=True)
    if args.scheduler not in (None, "local"):  # refused (within its 10 s) before anything is said or made
        from harness.parallel import check_scheduler

        check_scheduler(args.scheduler)
    say(f"sweep '{spec.name}': {spec.n_cases} cases into {out}", err=True)
    try:
        results = run_sweep(spec, out, workers, args.scheduler, args.quiet,
                            report=lambda text: say(text, err=True))
    except KeyboardInterrupt:
        stored = (f"finished cases are stored in {out}; run the same command to resume" if any((out / "parts").glob("*"))
                  else "no case had finished")
        say(f"\ninterrupted: {stored}", err=True)
        return 130
    table = summary_table(results)
    with output_set(out, ("summary.csv", "worst_cases.csv", "map_*.png")):  # the summaries of one gathering
        with whole(out / "summary.csv") as temporary:
            table.to_csv(temporary, index=False, float_format=CSV_FLOAT_FORMAT)
        with whole(out / "worst_cases.csv") as temporary:
            worst_cases(results).to_csv(temporary, index=False, float_format=CSV_FLOAT_FORMAT)
        maps = envelope_maps(results, out)
    say(markdown_table(table))
    ends = results["status"].value_counts()
    said = ", ".join(f"{int(n)} {status}" for status, n in ends.items())
    say(f"{len(results)} cases ({said}) in {out / 'results.parquet'}; "
          f"summary.csv, worst_cases.csv, {len(maps)} envelope map(s)")
    return 0


def add_parsers(sub) -> None:
    sweep = sub.add_parser("sweep", help="envelope sweeps and Monte Carlo from a TOML spec, resumable")
    sweep.add_argument("spec", help="the sweep specification (TOML)")
    sweep.add_argument("--out", default=None, help="result store folder (default ./sweep-NAME)")
    sweep.add_argument("--workers", type=integer, default=None, help="worker processes (default: the number of cores)")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS|local",
                       help="run on a Dask cluster: a scheduler address, or local for a LocalCluster")
    sweep.add_argument("--resume", action="store_true",
                       help="run only what is missing (also the default when the folder holds results)")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(func=cmd_sweep)
