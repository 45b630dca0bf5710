"""The b747-harness command line: points, run, linear.

Every bad input ends in one sentence on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
from pathlib import Path

import numpy as np

from harness.errors import HarnessError

BACKENDS = ("native", "jsbsim")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one sentence and exit 2, as for every other bad input
        self.exit(2, f"{self.prog}: error: {message}; see --help.\n")


def parse_assignments(items: list[str], option: str) -> dict[str, str]:
    """NAME=VALUE pairs of a repeatable option, refused when malformed."""
    result = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise HarnessError(f"{option} '{item}' is malformed; write it as NAME=VALUE.")
        result[name.strip()] = value.strip()
    return result


def _add_point_options(parser: argparse.ArgumentParser, default: str | None) -> None:
    parser.add_argument("--point", help=f"named flight point (see 'points'){f'; default {default}' if default else ''}")
    parser.add_argument("--mach", type=float, help="Mach number of a point inside the data envelope")
    parser.add_argument("--altitude-ft", type=float, help="altitude (ft) of a point given by --mach")
    parser.set_defaults(default_point=default)


def _resolve_point(args):
    from harness.flight_points import point_at, point_by_name

    if args.mach is not None or args.altitude_ft is not None:
        if args.point is not None:
            raise HarnessError("Give either --point or --mach with --altitude-ft, not both.")
        if args.mach is None or args.altitude_ft is None:
            raise HarnessError("--mach and --altitude-ft go together; give both.")
        return point_at(args.mach, args.altitude_ft)
    name = args.point or args.default_point
    if name is None:
        raise HarnessError("Give a flight point: --point NAME, or --mach M with --altitude-ft H.")
    return point_by_name(name)


def _json_safe(value):
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def cmd_points(args) -> int:
    from harness.flight_points import CHAPTER_8_POINTS, THESIS_POINTS, named_points

    points = named_points()
    if args.json:
        print(json.dumps({
            name: {"mach": p.mach, "altitude_ft": p.altitude_ft,
                   "source": "thesis Table 7.3" if name in THESIS_POINTS else
                   "thesis sections 8.2.2-8.2.3" if name in CHAPTER_8_POINTS else "NASA CR-2144 Table IX-3"}
            for name, p in points.items()
        }, indent=2))
        return 0
    print(f"{'name':<10} {'Mach':>6} {'altitude_ft':>12}")
    for name, p in points.items():
        print(f"{name:<10} {p.mach:>6g} {p.altitude_ft:>12,.0f}")
    return 0


def make_backend(args):
    """The backend named by --backend, with the options that apply to it."""
    if args.backend not in BACKENDS:
        raise HarnessError(f"Unknown backend '{args.backend}'; known backends: {', '.join(BACKENDS)}.")
    if args.turbulence not in (None, "moderate"):
        raise HarnessError(f"Turbulence '{args.turbulence}' is not available; accepted: moderate.")
    if args.backend == "native":
        from harness.equations import DEFAULT_EQUATIONS
        from harness.native import NativeBackend
        from harness.turbulence import DrydenTurbulence

        if args.aircraft_root is not None:
            raise HarnessError("--aircraft-root applies to the jsbsim backend only.")
        turbulence = DrydenTurbulence(args.turbulence, args.seed) if args.turbulence else None
        return NativeBackend(dt_s=args.dt_s, equations=args.equations or DEFAULT_EQUATIONS,
                             rudder_variant=args.rudder_variant or "thesis", turbulence=turbulence)
    from harness.jsbsim_backend import JSBSimBackend

    if args.equations not in (None, "full"):
        raise HarnessError(f"--equations {args.equations} applies to the native backend only; JSBSim resolves gravity "
                           "and kinematics exactly (the native 'full' equations).")
    if args.rudder_variant not in (None, "thesis"):
        raise HarnessError("--rudder-variant applies to the native backend only; the JSBSim aircraft file "
                           "holds the thesis's rudder.")
    return JSBSimBackend(dt_s=args.dt_s, aircraft_root_dir=args.aircraft_root,
                         turbulence_seed=args.seed if args.turbulence else None)


def _check_seed(seed: int) -> None:
    if not 0 <= seed < 2**32:
        raise HarnessError(f"--seed {seed} is not accepted; give a whole number from 0 to {2**32 - 1}.")


RUN_GRACE_S = 10.0  # wall time past --time-limit-s after which an outside controller's process is killed


def cmd_run(args) -> int:
    from controllers import BUILTIN_CONTROLLERS, make_controller
    from harness.disturbance import add_true_disturbance
    from harness.plotting import plot_result
    from harness.runner import simulate
    from harness.scenarios import scenario_by_name

    point = _resolve_point(args)
    scenario = scenario_by_name(args.scenario, parse_assignments(args.scenario_param, "--scenario-param"))
    controller = make_controller(args.controller, parse_assignments(args.param, "--param"))
    _check_seed(args.seed)
    if not (math.isfinite(args.time_limit_s) and args.time_limit_s > 0):
        raise HarnessError(f"--time-limit-s {args.time_limit_s:g} is not accepted; give a finite number of seconds "
                           "above 0.")
    backend = make_backend(args)
    run = functools.partial(simulate, backend, controller, scenario, [point], args.duration_s,
                            seed=args.seed if args.turbulence else None, time_limit_s=args.time_limit_s)
    if args.controller in BUILTIN_CONTROLLERS:
        result = run()[0]
    else:  # outside code runs in a child process: nothing it does can take the harness down
        from harness.containment import run_contained

        outcome = run_contained(run, time_limit_s=args.time_limit_s + RUN_GRACE_S)
        if outcome.failure is not None:
            raise HarnessError(f"Controller '{args.controller}' stopped the run: {outcome.failure}; nothing was "
                               "written.")
        result = outcome.value[0]
    add_true_disturbance(result, controller)

    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HarnessError(f"Cannot create output folder {out}: {exc.strerror}.") from None
    stem = f"{point.label}_{scenario.name}_{controller.name}_{backend.name}"
    csv_path = out / f"{stem}.csv"
    result.data.to_csv(csv_path, index=False)
    summary = {"status": result.status, "csv": str(csv_path), **result.summary()}
    if not args.no_plot:
        summary["png"] = str(plot_result(result, out / f"{stem}.png"))
    summary_path = out / f"{stem}.json"
    summary["json"] = str(summary_path)
    text = json.dumps(_json_safe(summary), indent=2)
    summary_path.write_text(text + "\n")
    if args.json:
        print(text)
    else:
        print(f"{scenario.name} at {point.label} with controller {controller.name} on {backend.name}: {result.status}"
              + (f" at {result.stop['time_s']} s ({result.stop['reason']})" if result.stop else ""))
        for key, value in result.metrics.items():
            print(f"  {key:<24} {'-' if value is None else f'{value:.4g}'}")
        if result.envelope.get("left_at_s") is not None:
            print(f"  left the data envelope at {result.envelope['left_at_s']:.2f} s")
        print(f"  wrote {csv_path}" + (f" and {summary['png']}" if "png" in summary else ""))
    return 0


def cmd_linear(args) -> int:
    from harness.linear import lateral_modes, linearise, longitudinal_modes

    point = _resolve_point(args)
    longitudinal, lateral = linearise(point, args.equations)
    report = {
        "point": {"name": point.name, "mach": point.mach, "altitude_ft": point.altitude_ft},
        "equations": args.equations,
        "longitudinal": longitudinal_modes(longitudinal),
        "lateral": lateral_modes(lateral),
        "models": {
            name: {"states": list(m.states), "inputs": list(m.inputs), "A": m.a.tolist(), "B": m.b.tolist()}
            for name, m in (("longitudinal", longitudinal), ("lateral", lateral))
        },
    }
    if args.json:
        print(json.dumps(_json_safe(report), indent=2))
        return 0
    print(f"Linear modes at {point.label} (M {point.mach:g}, {point.altitude_ft:,.0f} ft), {args.equations} equations")
    for group in ("longitudinal", "lateral"):
        for mode, values in report[group].items():
            text = ", ".join(f"{k} {v:.4g}" for k, v in values.items())
            print(f"  {group:<12} {mode:<12} {text}")
    with np.printoptions(precision=5, suppress=False, linewidth=120):
        for name, model in (("longitudinal", longitudinal), ("lateral", lateral)):
            print(f"\n{name} A, states {', '.join(model.states)}:\n{model.a}")
            print(f"{name} B, inputs {', '.join(model.inputs)}:\n{model.b}")
    return 0


def _print_cases(cases: list[dict]) -> None:
    for case in cases:
        verdict = "pass" if case["pass"] else "FAIL"
        print(f"{case['scenario']} at {case['point']} ({case['controller']}): {verdict}"
              f"  [runs: native {case['status']['native']}, jsbsim {case['status']['jsbsim']}]")
        print(f"  {'signal':<14} {'pct_diff':>9} {'tol %':>7} {'max|diff|':>11} {'rms':>11} {'excited':>8}  verdict")
        for name, v in case["signals"].items():
            print(f"  {name:<14} {v['pct_diff']:>9.3f} {v['tolerance_pct']:>7g} {v['max_abs_diff']:>11.3e} "
                  f"{v['rms']:>11.3e} {'yes' if v['excited'] else 'no':>8}  {'pass' if v['pass'] else 'FAIL'}")


def _write_cases(cases: list[dict], runs: dict, out: Path, stem: str) -> Path:
    import pandas as pd

    from harness.plotting import plot_comparison

    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HarnessError(f"Cannot create output folder {out}: {exc.strerror}.") from None
    rows = [{"point": c["point"], "scenario": c["scenario"], "controller": c["controller"], "signal": name, **v}
            for c in cases for name, v in c["signals"].items()]
    csv_path = out / f"{stem}.csv"
    pd.DataFrame(rows).to_csv(csv_path, index=False)
    for case in cases:
        native, jsbsim = runs[(case["point"], case["scenario"], case["controller"])]
        plot_comparison(native, jsbsim, case,
                        out / f"{stem}_{case['point']}_{Path(case['scenario']).stem}_{case['controller']}.png")
    return csv_path


def cmd_crosscheck(args) -> int:
    from controllers import make_controller
    from harness.campaigns import points_of
    from harness.crosscheck import DEFAULT_CLOSED_LOOP, DEFAULT_POINTS, DEFAULT_SCENARIOS, crosscheck
    from harness.scenarios import scenario_by_name

    points = points_of(args.point or DEFAULT_POINTS)
    if args.controller is None:
        # the default: the open-loop doublets (or the scenarios given), then the closed-loop cases
        plan = [("none", args.scenario or list(DEFAULT_SCENARIOS))]
        if not args.scenario:
            plan += [(controller, [scenario]) for controller, scenario in DEFAULT_CLOSED_LOOP]
    else:
        plan = [(args.controller, args.scenario or list(DEFAULT_SCENARIOS))]
    for controller, scenarios in plan:
        make_controller(controller)
        for name in scenarios:
            scenario_by_name(name)
    cases, runs = [], {}
    for controller, scenarios in plan:
        more_cases, more_runs = crosscheck(points, scenarios, controller, args.dt_s, args.aircraft_root,
                                           args.duration_s)
        cases += more_cases
        runs.update(more_runs)
    csv_path = _write_cases(cases, runs, Path(args.out), "crosscheck")
    passed = all(c["pass"] for c in cases)
    if args.json:
        print(json.dumps(_json_safe({"pass": passed, "csv": str(csv_path), "cases": cases}), indent=2))
    else:
        _print_cases(cases)
        print(f"cross-check {'passed' if passed else 'FAILED'}: {sum(c['pass'] for c in cases)} of {len(cases)} cases; "
              f"wrote {csv_path} and difference plots")
    return 0 if passed else 1


def cmd_script(args) -> int:
    from harness.scripted import check_script

    case, native, scripted = check_script(Path(args.script), args.aircraft_root)
    runs = {(case["point"], case["scenario"], case["controller"]): (native, scripted)}
    csv_path = _write_cases([case], runs, Path(args.out), Path(args.script).stem)
    if args.json:
        print(json.dumps(_json_safe({"pass": case["pass"], "csv": str(csv_path), "cases": [case]}), indent=2))
    else:
        _print_cases([case])
        print(f"wrote {csv_path}")
    return 0 if case["pass"] else 1


def cmd_controllers(args) -> int:
    from controllers import BUILTIN_CONTROLLERS
    from controllers.loading import outside_controllers

    sources = [(BUILTIN_CONTROLLERS, "built-in"), (outside_controllers(), "plug-in")]
    listing = [{"name": name, "parameters": {k: p.default for k, p in cls.parameters.items()},
                "equations": getattr(cls, "equations", ""), "description": getattr(cls, "description", ""),
                "source": source}
               for found, source in sources for name, cls in found.items()]
    if args.json:
        print(json.dumps(listing, indent=2))
        return 0
    for entry in listing:
        params = ", ".join(f"{k}={v}" for k, v in entry["parameters"].items()) or "-"
        origin = "" if entry["source"] == "built-in" else " [plug-in]"
        print(f"{entry['name']:<22} {entry['description']}{origin}\n{'':<22} thesis {entry['equations'] or '-'}; {params}")
    return 0


def cmd_classical(args) -> int:
    from controllers.classical import classical_figures

    figures = classical_figures()
    if args.json:
        print(json.dumps(_json_safe(figures), indent=2))
        return 0
    print(f"Chapter 3 laws on the linear model at {figures['design_point']}")
    for law in ("pitch_rate_feedback", "pi_pole_placement", "cstar"):
        print(f"\n{law}")
        for key, value in figures[law].items():
            if isinstance(value, dict):
                text = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in value.items())
                print(f"  {key:<22} {text}")
            else:
                print(f"  {key:<22} {value:.6g}" if isinstance(value, float) else f"  {key:<22} {value}")
    return 0


def cmd_zero_dynamics(args) -> int:
    from controllers.zero_dynamics import zero_dynamics
    from harness.flight_points import named_points

    report = {name: zero_dynamics(point) for name, point in named_points().items()}
    if args.json:
        print(json.dumps(_json_safe(report), indent=2))
        return 0
    print("Zero dynamics of the NDI inversions (outputs held at zero); eigenvalues in 1/s")
    for name, z in report.items():
        for mode in ("longitudinal", "lateral"):
            v = z[mode]
            values = ", ".join(f"{re:.4g}" + (f"{im:+.4g}j" if im else "") for re, im in v["eigenvalues"])
            print(f"  {name:<9} {mode:<12} {'stable' if v['stable'] else 'NOT stable':<10} "
                  f"({v['zeros_at_origin']} at the origin)  {values}")
    return 0


def _progress(done: int, total: int, label: str) -> None:
    from harness.progress import show

    show(done, total, f"series  {label[:40]:<40}")


def cmd_assess(args) -> int:
    from harness.assessment import assess, markdown_table
    from harness.campaigns import CAMPAIGNS

    from harness.campaigns import add_outside_campaign

    names = args.campaign or ([] if args.controller else list(CAMPAIGNS))
    for reference in args.controller or []:
        names.append(add_outside_campaign(reference))
    unknown = [n for n in names if n not in CAMPAIGNS]
    if unknown:
        raise HarnessError(f"Unknown campaign '{unknown[0]}'; known campaigns: {', '.join(CAMPAIGNS)}.")
    if args.backend not in BACKENDS:
        raise HarnessError(f"Unknown backend '{args.backend}'; known backends: {', '.join(BACKENDS)}.")
    _check_seed(args.seed)

    def native(turbulent: bool, seed: int):
        from harness.native import NativeBackend
        from harness.turbulence import DrydenTurbulence

        return NativeBackend(dt_s=args.dt_s, equations=args.equations,
                             turbulence=DrydenTurbulence("moderate", seed) if turbulent else None)

    def jsbsim(turbulent: bool, seed: int):
        from harness.jsbsim_backend import JSBSimBackend

        return JSBSimBackend(dt_s=args.dt_s, turbulence_seed=seed if turbulent else None)

    progress = None if args.quiet else _progress
    if args.backend == "native":
        report = assess(names, native, "native", Path(args.out), args.seed, progress)
    else:
        report = assess(names, jsbsim, "jsbsim", Path(args.out), args.seed, progress, native_backend=native)
    print(markdown_table(report["summary"]))
    claims = report["claims"]
    print(f"\n{len(claims)} thesis claims compared, {int((claims['reason'] != '').sum())} differ "
          f"(thesis_vs_ours.csv); report: {report['files']['index']}")
    return 0


def cmd_sweep(args) -> int:
    import os

    from harness.assessment import markdown_table
    from harness.sweep import run_sweep
    from harness.sweep_spec import load_spec
    from harness.sweep_summary import envelope_maps, summary_table

    spec = load_spec(Path(args.spec))
    out = Path(args.out or f"sweep-{spec.name}")
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise HarnessError(f"--workers {workers} is not accepted; use 1 or more.")
    if out.exists() and not args.resume and any((out / "parts").glob("*.parquet")):
        print(f"{out} exists: resuming (only missing cases run)", file=sys.stderr)
    print(f"sweep '{spec.name}': {spec.n_cases} cases into {out}", file=sys.stderr)
    try:
        results = run_sweep(spec, out, workers, args.scheduler, args.quiet,
                            report=lambda text: print(text, file=sys.stderr))
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished cases are stored in {out}; run the same command to resume", file=sys.stderr)
        return 130
    table = summary_table(results)
    table.to_csv(out / "summary.csv", index=False)
    maps = envelope_maps(results, out)
    print(markdown_table(table))
    print(f"{len(results)} cases ({int((results['status'] == 'failed').sum())} failed) in {out / 'results.parquet'}; "
          f"summary.csv, {len(maps)} envelope map(s)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from harness.equations import DEFAULT_EQUATIONS, EQUATION_VARIANTS
    from harness.native import DEFAULT_DT_S

    parser = _Parser(prog="b747-harness", description="Evaluation harness for nonlinear flight control of the B747.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    points = sub.add_parser("points", help="list the named flight points")
    points.add_argument("--json", action="store_true", help="print one JSON object")
    points.set_defaults(func=cmd_points)

    run = sub.add_parser("run", help="run one case and write its time histories")
    run.add_argument("--backend", default="native", help="plant backend: native (default) or jsbsim")
    run.add_argument("--controller", default="none",
                     help="controller: a built-in or installed name, package.module:Class or file.py:Class (default none)")
    run.add_argument("--scenario", default="elevator-doublet", help="scenario name (default elevator-doublet)")
    _add_point_options(run, "cruise")
    run.add_argument("--duration-s", type=float, default=None, help="run length (default: the scenario's)")
    run.add_argument("--dt-s", type=float, default=DEFAULT_DT_S, help=f"fixed step (default {DEFAULT_DT_S} s)")
    run.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="controller parameter (repeatable)")
    run.add_argument("--scenario-param", action="append", default=[], metavar="NAME=VALUE",
                     help="scenario parameter, e.g. amplitude_deg_s=2 (repeatable)")
    run.add_argument("--equations", default=None, choices=EQUATION_VARIANTS,
                     help="native only: gravity and Euler kinematics, full (default; CR-2144's modes, what JSBSim "
                          "computes) or thesis, the small-angle (6.21)-(6.22) as printed")
    run.add_argument("--rudder-variant", default=None, choices=("thesis", "ferreres1999"),
                     help="native only: rudder actuator numerator, thesis 12.6 s^2 or Ferreres 2.6 s^2 (default thesis)")
    run.add_argument("--aircraft-root", default=None, metavar="DIR",
                     help="jsbsim only: a JSBSim root holding aircraft/b747/b747.xml (default: the packaged one)")
    run.add_argument("--time-limit-s", type=float, default=600.0,
                     help="wall-time limit of the run; a controller that blocks stops as 'timeout' (default 600)")
    run.add_argument("--turbulence", default=None, metavar="SEVERITY",
                     help="moderate: Dryden turbulence of MIL-F-8785C (native) or JSBSim's own (jsbsim)")
    run.add_argument("--seed", type=int, default=0, help="turbulence seed (default 0)")
    run.add_argument("--out", default="runs", help="output folder (default ./runs)")
    run.add_argument("--no-plot", action="store_true", help="do not write the PNG plot")
    run.add_argument("--json", action="store_true", help="print one JSON object (status, metrics, csv, ...)")
    run.set_defaults(func=cmd_run)

    assess = sub.add_parser("assess", help="the thesis's campaigns graded, with the report (the main job)")
    assess.add_argument("--backend", default="native", help="native (default) or jsbsim (then native too, compared)")
    assess.add_argument("--campaign", nargs="+", action="extend", metavar="NAME",
                        help="campaigns (default: all, or none when --controller is given)")
    assess.add_argument("--controller", action="append", metavar="NAME",
                        help="grade an outside controller (installed name, module:Class or file.py:Class) at the "
                             "four points beside the thesis's best, adaptive P-SMC (repeatable)")
    assess.add_argument("--out", default="assessment", help="report folder (default ./assessment)")
    assess.add_argument("--dt-s", type=float, default=DEFAULT_DT_S, help=f"fixed step (default {DEFAULT_DT_S} s)")
    assess.add_argument("--seed", type=int, default=0, help="turbulence seed (default 0)")
    assess.add_argument("--equations", default=DEFAULT_EQUATIONS, choices=EQUATION_VARIANTS,
                        help=f"the native plant's equations (default {DEFAULT_EQUATIONS}; thesis: (6.21)-(6.22) as "
                             "printed); with --backend jsbsim, those of the native comparison")
    assess.add_argument("--quiet", action="store_true", help="no progress bar")
    assess.set_defaults(func=cmd_assess)

    sweep = sub.add_parser("sweep", help="envelope sweeps and Monte Carlo from a TOML spec, resumable")
    sweep.add_argument("spec", help="the sweep specification (TOML)")
    sweep.add_argument("--out", default=None, help="result store folder (default ./sweep-NAME)")
    sweep.add_argument("--workers", type=int, default=None, help="worker processes (default: the number of cores)")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS|local",
                       help="run on a Dask cluster: a scheduler address, or local for a LocalCluster")
    sweep.add_argument("--resume", action="store_true",
                       help="run only what is missing (also the default when the folder holds results)")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(func=cmd_sweep)

    check = sub.add_parser("crosscheck", help="run the same cases on the native and JSBSim backends and compare them")
    check.add_argument("--point", nargs="+", action="extend", metavar="NAME|MACH/ALTITUDE_FT",
                       help="flight points, named or MACH/ALTITUDE_FT (default climb cruise descent approach)")
    check.add_argument("--scenario", nargs="+", action="extend", metavar="NAME",
                       help="scenarios (default elevator-doublet aileron-doublet rudder-doublet)")
    check.add_argument("--controller", default=None,
                       help="controller of every case (default: none, open loop, for the doublets, then do-smc-p "
                            "with q-step and ndi-lateral-p with p-step)")
    check.add_argument("--duration-s", type=float, default=None, help="run length (default: the scenario's)")
    check.add_argument("--dt-s", type=float, default=DEFAULT_DT_S, help=f"fixed step of both (default {DEFAULT_DT_S} s)")
    check.add_argument("--aircraft-root", default=None, metavar="DIR", help="JSBSim root (default: the packaged one)")
    check.add_argument("--out", default="crosscheck", help="folder for the CSV and difference plots (default ./crosscheck)")
    check.add_argument("--json", action="store_true", help='print one JSON object {"pass": .., "cases": [..]}')
    check.set_defaults(func=cmd_crosscheck)

    script = sub.add_parser("script", help="run a JSBSim script and compare it with the native plant replaying its inputs")
    script.add_argument("script", help="a JSBSim <runscript> file, e.g. scripts/b747_cruise_doublets.xml")
    script.add_argument("--aircraft-root", default=None, metavar="DIR", help="JSBSim root (default: the packaged one)")
    script.add_argument("--out", default="script-check", help="folder for the CSV and plots (default ./script-check)")
    script.add_argument("--json", action="store_true", help="print one JSON object")
    script.set_defaults(func=cmd_script)

    for name, func, text in (
        ("controllers", cmd_controllers, "list the controllers with their parameters and defaults"),
        ("classical", cmd_classical, "the thesis's chapter-3 laws on the FC8 linear model"),
        ("zero-dynamics", cmd_zero_dynamics, "zero dynamics of the NDI inversions at every named point"),
    ):
        report = sub.add_parser(name, help=text)
        report.add_argument("--json", action="store_true", help="print one JSON object")
        report.set_defaults(func=func)

    linear = sub.add_parser("linear", help="linearise the native plant and print its modes")
    _add_point_options(linear, None)
    linear.add_argument("--equations", default=DEFAULT_EQUATIONS, choices=EQUATION_VARIANTS,
                        help=f"equation variant (default {DEFAULT_EQUATIONS})")
    linear.add_argument("--json", action="store_true", help="print one JSON object")
    linear.set_defaults(func=cmd_linear)
    return parser


def _terminate(signum, frame):
    raise KeyboardInterrupt  # SIGTERM stops a command as Ctrl-C does: what is finished stays stored


def main(argv: list[str] | None = None) -> int:
    import signal

    parser = build_parser()
    args = parser.parse_args(argv)
    import threading

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        return args.func(args)
    except HarnessError as exc:
        print(f"b747-harness: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nb747-harness: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a reader that stopped early, e.g. head
        sys.stderr.close()
        return 0
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
