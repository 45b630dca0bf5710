"""The argparse types of every number a command takes, read by the one parser of numbers as a person types them
(harness.units.parse_number: ASCII decimal notation, as docs/cli.md states). Python's own ``float`` and ``int``
read more than that (full-width digits, ``1_000``, ``nan``, ``infinity``), so an option typed with them would
take an input the user did not mean; these types refuse it in argparse's one sentence, naming the value and
what is accepted."""

from __future__ import annotations

import argparse
import math
import re

from harness.units import parse_number

_WHOLE = re.compile(r"[+-]?[0-9]+")


def decimal(text: str) -> float:
    """argparse type: a finite number written in ASCII decimal notation (0.5, -3, 1e-3)."""
    try:
        value = parse_number(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}' is not a number; give a finite decimal number such as 0.78 or 1e-3")
    return value


def positive(text: str) -> float:
    """argparse type: a finite number above zero (a duration, a step, a limit)."""
    value = decimal(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"'{text}' is not above zero; give a finite number above zero")
    return value


def integer(text: str) -> int:
    """argparse type: a whole number written in ASCII digits (no separators, no exponent)."""
    stripped = text.strip()
    if not stripped.isascii() or not _WHOLE.fullmatch(stripped):
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number; give ASCII digits such as 200")
    return int(stripped)

