"""b747-harness trim, plot and margins: the reference condition of a point on either backend, runs overlaid,
and a controller's stability margins."""

from __future__ import annotations

import json
from pathlib import Path

from harness.cli.common import add_point_options, resolve_point
from harness.errors import HarnessError
from harness.outputs import json_safe
from harness.units import G0_FPS2

DEFAULT_SIGNALS = ("q_rad_s", "p_rad_s", "r_rad_s", "elevator_rad", "aileron_rad", "rudder_rad")


def cmd_trim(args) -> int:
    from harness.flight_points import reference_condition
    from harness.plant.aircraft_data import default_schedule

    if args.backend not in ("native", "jsbsim"):
        raise HarnessError(f"Backend '{args.backend}' is not available; accepted: native, jsbsim.")
    point = resolve_point(args)
    ref = reference_condition(point)
    if args.backend == "jsbsim":
        from harness.jsbsim.backend import accelerations_at_trim
    else:
        from harness.plant.native import accelerations_at_trim
    report = {
        "point": {"name": point.name, "mach": point.mach, "altitude_ft": point.altitude_ft},
        "backend": args.backend,
        "reference": {"tas_fps": ref.tas_fps, "alpha_rad": ref.alpha_rad, "theta_rad": ref.theta_rad,
                      "u0_fps": ref.u_fps, "w0_fps": ref.w_fps, "weight_lb": ref.mass_slug * G0_FPS2,
                      "mass_slug": ref.mass_slug, "Ix_slugft2": ref.Ix_slugft2, "Iy_slugft2": ref.Iy_slugft2,
                      "Iz_slugft2": ref.Iz_slugft2, "Ixz_slugft2": ref.Ixz_slugft2,
                      "dynamic_pressure_psf": ref.dynamic_pressure_psf, "vc_kts": ref.vc_kts},
        "derivatives": default_schedule().lookup_named(point.mach, point.altitude_ft),
        "accelerations": accelerations_at_trim(point),
    }
    if args.json:
        print(json.dumps(json_safe(report), indent=2))
        return 0
    print(f"Trim at {point.label} (M {point.mach:g}, {point.altitude_ft:,.0f} ft), gamma = 0, {args.backend} backend")
    for key, value in report["reference"].items():
        print(f"  {key:<22} {value:.6g}")
    print("  accelerations at trim (must be zero):")
    for key, value in report["accelerations"].items():
        print(f"    {key:<20} {value:.3g}")
    print("  derivatives of the tables at the point:")
    for key, value in report["derivatives"].items():
        print(f"    {key:<20} {value:.6g}")
    return 0


def cmd_plot(args) -> int:
    from harness.plotting import plot_overlay

    paths = [Path(p) for p in args.runs]
    missing = [p for p in paths if not p.is_file()]
    if missing:
        raise HarnessError(f"Run file {missing[0]} does not exist; give the CSVs that run (or sweep histories) wrote.")
    signals = tuple(s.strip() for s in args.signals.split(",") if s.strip()) if args.signals else None
    out = plot_overlay(paths, signals or DEFAULT_SIGNALS, Path(args.out), signals is not None)
    print(f"wrote {out}")
    return 0


def cmd_margins(args) -> int:
    from controllers import BUILTIN_CONTROLLERS, make_controller
    from harness.assess.margins import CHANNELS, linear_margins, nonlinear_margins
    from harness.backend import make_backend
    from harness.cli.common import parse_assignments

    point = resolve_point(args)
    params = parse_assignments(args.param, "--param")
    controller = make_controller(args.controller, params)
    channel = args.channel or {scenario: name for name, (scenario, _, _) in CHANNELS.items()}.get(
        getattr(controller, "scenario", "q-step"), "elevator")
    if channel not in CHANNELS:
        raise HarnessError(f"--channel {channel} is not accepted; accepted: {', '.join(CHANNELS)}.")
    make_backend(args.backend)  # refuse a bad backend now, in one sentence

    def find():
        return nonlinear_margins(lambda: make_controller(args.controller, params),
                                 lambda: make_backend(args.backend), point, channel)

    if args.controller in BUILTIN_CONTROLLERS:
        figures = find()
    else:  # outside code runs in a child process: nothing it does can take the harness down
        from harness.containment import run_contained

        outcome = run_contained(find)
        if outcome.failure is not None:
            raise HarnessError(f"Controller '{args.controller}' stopped the margin search: {outcome.failure}.")
        figures = outcome.value
    report = {"point": {"name": point.name, "mach": point.mach, "altitude_ft": point.altitude_ft},
              "controller": controller.name, "channel": channel, "backend": args.backend, **figures}
    if hasattr(controller, "loop_transfer"):
        report["linear"] = linear_margins(controller.loop_transfer(point, channel))
    if args.json:
        print(json.dumps(json_safe(report), indent=2))
        return 0
    print(f"Stability margins of {controller.name} at {point.label}, loop broken at the {channel} actuator's input")
    for entry in [report, *([report["linear"]] if "linear" in report else [])]:
        gm = entry["gain_margin_db"]
        print(f"  {entry['method']:<10} gain margin {_db(gm['lower'])} / {_db(gm['upper'])} dB (lower / upper), "
              f"phase {_number(entry['phase_margin_deg'], 'deg')}, delay {_number(entry['delay_margin_s'], 's')}, "
              f"crossover {_number(entry['crossover_rad_s'], 'rad/s')}")
    return 0


def _db(value) -> str:
    return "-" if value is None else f"{value:+.3g}"


def _number(value, unit: str) -> str:
    return "-" if value is None else f"{value:.3g} {unit}"


def add_parsers(sub) -> None:
    trim = sub.add_parser("trim", help="the reference condition of a point, and the accelerations there")
    add_point_options(trim, None)
    trim.add_argument("--backend", default="native", help="native (default) or jsbsim: JSBSim's own accelerations")
    trim.add_argument("--json", action="store_true", help="print one JSON object")
    trim.set_defaults(func=cmd_trim)

    plot = sub.add_parser("plot", help="overlay runs (their CSVs, either backend) in one figure")
    plot.add_argument("runs", nargs="+", metavar="RUN.csv", help="run CSVs written by run, crosscheck or a script")
    plot.add_argument("--signals", default=None, metavar="NAME,NAME",
                      help=f"State fields to draw, comma-separated (default: those of {', '.join(DEFAULT_SIGNALS)} "
                           "the runs hold)")
    plot.add_argument("--out", default="overlay.png", help="the figure (default ./overlay.png)")
    plot.set_defaults(func=cmd_plot)

    margins = sub.add_parser("margins", help="a controller's stability margins, the loop broken at an actuator")
    margins.add_argument("--controller", required=True, help="a built-in or installed name, module:Class or file.py:Class")
    margins.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="controller parameter")
    add_point_options(margins, "cruise")
    margins.add_argument("--channel", default=None, help="elevator, aileron or rudder (default: the law's own)")
    margins.add_argument("--backend", default="native", help="native (default) or jsbsim, for the nonlinear search")
    margins.add_argument("--json", action="store_true", help="print one JSON object")
    margins.set_defaults(func=cmd_margins)
