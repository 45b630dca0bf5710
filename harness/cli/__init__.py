"""The b747-harness command line: one module per command group, each with its parsers beside its handlers
(run: points, run, linear; analyse: trim, plot; assess; sweep; jsbsim: crosscheck, script; info:
controllers, classical, zero-dynamics).

Every bad input ends in one sentence on stderr and exit status 2, never a traceback; SIGTERM and Ctrl-C
end a command with status 130.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from harness.errors import HarnessError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one sentence and exit 2, as for every other bad input
        self.exit(2, f"{self.prog}: error: {message}; see --help.\n")


def build_parser() -> argparse.ArgumentParser:
    from harness.cli import analyse, assess, info, jsbsim, run, sweep

    from importlib.metadata import PackageNotFoundError, version

    try:
        installed = version("b747-harness")
    except PackageNotFoundError:  # run from a checkout that is not installed
        installed = "unknown (not installed)"
    parser = _Parser(prog="b747-harness", description="Evaluation harness for nonlinear flight control of the B747.")
    parser.add_argument("--version", action="version", version=f"b747-harness {installed}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for group in (run, analyse, assess, sweep, jsbsim, info):
        group.add_parsers(sub)
    return parser


def _terminate(signum, frame):
    raise KeyboardInterrupt  # SIGTERM stops a command as Ctrl-C does: what is finished stays stored


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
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
