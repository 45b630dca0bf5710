"""The controller interface every control law implements, built-in or brought by a user.

A controller sees the backend's ``State`` (arrays of N cases) and the scenario's ``Command`` and
returns surface commands in rad, perturbations from trim, one array of shape (N,) per surface.
It never imports a backend. Parameters are declared once, as ``Parameter`` entries of the class
attribute ``parameters``; the harness validates ``--param NAME=VALUE`` against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Mapping

import numpy as np

from harness.state import Surfaces
from harness.errors import HarnessError
from harness.state import Command, State


@dataclass(frozen=True)
class Parameter:
    """A controller parameter: its default (which fixes its type), what it means (with units), and
    whether the law needs it positive."""

    default: float | str
    description: str
    positive: bool = False

    def parse(self, controller: str, name: str, value: object) -> float | str:
        if isinstance(self.default, str):
            return str(value)
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise HarnessError(f"Parameter {name}={value!r} of controller '{controller}' is not a number.") from None
        if not math.isfinite(number):
            raise HarnessError(f"Parameter {name}={value} of controller '{controller}' must be finite.")
        if self.positive and number <= 0:
            raise HarnessError(f"Parameter {name}={value} of controller '{controller}' must be positive "
                               f"({self.description}).")
        return number


class Controller:
    """Base class of all controllers. Subclasses set ``name``, ``parameters`` and ``update``."""

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    equations: ClassVar[str] = ""  # the thesis equations the law implements, e.g. "(7.4), (7.18)"
    parameters: ClassVar[Mapping[str, Parameter]] = {}

    def __init__(self, **params: object):
        unknown = sorted(set(params) - set(self.parameters))
        if unknown:
            accepted = ", ".join(self.parameters) or "none"
            raise HarnessError(
                f"Controller '{self.name}' has no parameter '{unknown[0]}'; accepted: {accepted}."
            )
        self.params = {
            key: spec.parse(self.name, key, params[key]) if key in params else spec.default
            for key, spec in self.parameters.items()
        }

    def reset(self, state: State, dt_s: float) -> None:
        """Called once with the initial state of every case, before the first update."""

    def update(self, t_s: float, state: State, command: Command) -> Surfaces:
        raise NotImplementedError

    def signals(self) -> dict[str, np.ndarray]:
        """Internal signals worth keeping (estimates, surfaces), arrays of shape (N,), read after
        every update and recorded by the runner as extra columns. Units in the names."""
        return {}
