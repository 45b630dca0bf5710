"""What the runner needs of a plant: the Backend protocol, and the base the two backends share.

The ground floor of the backends: the native plant (harness.plant.native) and the JSBSim backend
(harness.jsbsim.backend) import it; the factory that names and builds them (harness.backend) sits above.
"""

from __future__ import annotations

from typing import Protocol, Sequence

from harness.errors import HarnessError
from harness.flight_points import FlightPoint, ReferenceCondition
from harness.state import State, Surfaces


class Backend(Protocol):
    """A plant of N cases advancing in lockstep at a fixed step.

    ``reset`` puts case i at the trim of ``points[i]``; ``step`` applies surface commands (rad,
    perturbations from trim, arrays of shape (N,)) for one step of ``dt_s`` and returns the new state.
    """

    name: str
    dt_s: float
    max_batch: int | None  # the most cases one batch may hold (None: no limit)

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
