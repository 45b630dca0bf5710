"""The one interface through which the runner drives a plant: native or JSBSim."""

from __future__ import annotations

from typing import Protocol, Sequence

from harness.actuators import Surfaces
from harness.errors import HarnessError
from harness.flight_points import FlightPoint, ReferenceCondition
from harness.state import State


class Backend(Protocol):
    """A plant of N cases advancing in lockstep at a fixed step.

    ``reset`` puts case i at the trim of ``points[i]``; ``step`` applies surface commands (rad,
    perturbations from trim, arrays of shape (N,)) for one step of ``dt_s`` and returns the new state.
    """

    name: str
    dt_s: float

    def reset(self, points: Sequence[FlightPoint]) -> State: ...

    def step(self, commands: Surfaces) -> State: ...

    @property
    def state(self) -> State: ...

    @property
    def references(self) -> Sequence[ReferenceCondition]: ...

    def options(self) -> dict:
        """The backend's settings, for a run's metadata."""
        ...


class BackendBase:
    """What the two backends share: the current state and the per-case reference conditions."""

    def __init__(self):
        self._state: State | None = None
        self._references: list[ReferenceCondition] = []

    @property
    def references(self) -> list[ReferenceCondition]:
        return self._references

    @property
    def state(self) -> State:
        if self._state is None:
            raise RuntimeError("reset() the backend before reading its state")
        return self._state

    @staticmethod
    def check_points(points: Sequence[FlightPoint]) -> None:
        if len(points) == 0:
            raise HarnessError("A batch needs at least one flight point.")
