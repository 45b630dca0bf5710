"""b747-harness specs: the specification sheets, every spec and constant with its source (harness.specs)."""

from __future__ import annotations

import json

from harness.cli.common import add_specs_option, sheets_of
from harness.console import say
from harness.errors import HarnessError
from harness.outputs import json_safe


def cmd_specs(args) -> int:
    sheets = sheets_of(args)
    if args.sheet is not None and args.sheet not in sheets:
        raise HarnessError(f"--sheet {args.sheet} is not accepted; accepted: {', '.join(sheets)}.")
    chosen = [sheets[args.sheet]] if args.sheet else list(sheets.values())
    if args.json:
        say(json.dumps(json_safe({"sheets": [sheet.to_json() for sheet in chosen]}), indent=2))
        return 0
    for sheet in chosen:
        say(f"sheet {sheet.name}: {sheet.description}")
        for spec in sheet.specs.values():
            say(f"  {spec.id:<24} {spec.spec_class:<10} {spec.criterion}")
            say(f"  {'':<24} {spec.quantity} on {', '.join(spec.manoeuvre)}, window {spec.window}; {SENSE_WORDS[spec.sense]} "
                f"{_boundaries(spec.boundaries)}")
            say(f"  {'':<24} source: {spec.source}" + (f" (reason: {spec.reason})" if spec.reason else ""))
        say("  constants:")
        for constant in sheet.constants.values():
            why = f"; {constant.reason}" if constant.reason else ""
            say(f"    {constant.name} = {constant.value:g} {constant.unit} (range {constant.range[0]:g} to "
                f"{constant.range[1]:g}; {constant.source}{why})")
    return 0


SENSE_WORDS = {"upper": "at most", "lower": "at least", "abs-upper": "in magnitude at most", "band": "within"}


def _boundaries(bounds: dict) -> str:
    def one(value):
        if isinstance(value, dict):
            return ", ".join(f"{k} {one(v)}" for k, v in value.items())
        if isinstance(value, list):
            return "[" + ", ".join(f"{v:g}" for v in value) + "]"
        return f"{value:g}"

    return one(bounds)


def add_parsers(sub) -> None:
    specs = sub.add_parser("specs", help="the specification sheets: every criterion and constant that decides a "
                                         "verdict, with its boundaries and source")
    specs.add_argument("--sheet", default=None, help="one sheet: handling or thesis (default: both)")
    specs.add_argument("--json", action="store_true", help="print one JSON object")
    add_specs_option(specs)
    specs.set_defaults(func=cmd_specs)
