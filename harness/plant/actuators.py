"""Surface actuators of the thesis (section 7.2, Table 7.1), batch-first and discretised as JSBSim does.

Each surface, in order: the command is clipped to the position limit, passed through its transfer
function (Tustin / bilinear discretisation, as JSBSim's ``second_order_filter`` and ``lag_filter``),
then a 60 deg/s rate limit, then the position limit. The rate limiter remembers its own previous
output, as JSBSim's ``actuator`` component does; because the command is clipped first, it can run past
the position limit only by the filter's overshoot, while the surface sits on its stop.
Commands and positions are perturbations from the trim deflection, in rad.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from harness.plant.aircraft_data import read_actuators, read_rudder_limit_schedule
from harness.errors import HarnessError
from harness.state import Surfaces
from harness.units import RAD_PER_DEG

SURFACES = ("elevator", "aileron", "rudder")
RUDDER_VARIANTS = ("thesis", "ferreres1999")


def clamp(x: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """np.clip without its per-call overhead (it dominates at N = 1)."""
    return np.minimum(np.maximum(x, low), high)


class TustinFilter:
    """A SISO transfer function discretised with the bilinear transform, advancing N cases at once.

    The filter state has shape (order, N); input and output are arrays of shape (N,).
    """

    def __init__(self, numerator, denominator, dt_s: float, n_cases: int):
        from scipy import signal  # imported here: commands that step no actuator start without it

        a, b, c, d = signal.tf2ss(numerator, denominator)
        self._a, self._b, self._c, dd, _ = signal.cont2discrete((a, b, c, d), dt_s, method="bilinear")
        self._d = float(dd[0, 0])
        self._x = np.zeros((len(self._b), n_cases))

    def reset(self, initial_input: np.ndarray) -> None:
        """Start at steady state for the given input (JSBSim filters start at their input, see notes)."""
        steady = np.linalg.solve(np.eye(len(self._b)) - self._a, self._b)
        self._x = steady @ np.atleast_2d(initial_input)

    def step(self, u: np.ndarray) -> np.ndarray:
        y = _times(self._c, self._x)[0] + self._d * u
        self._x = _times(self._a, self._x) + self._b * u
        return y


def _times(matrix: np.ndarray, x: np.ndarray) -> np.ndarray:
    """matrix @ x for a small matrix, summed in one fixed order: a case gets the same bits whatever the
    batch size (BLAS picks its kernel, and its summation order, by the size)."""
    out = matrix[:, :1] * x[0]
    for j in range(1, matrix.shape[1]):
        out = out + matrix[:, j:j + 1] * x[j]
    return out


@dataclass(frozen=True)
class ActuatorSpec:
    surface: str
    numerator: tuple[float, ...]
    denominator: tuple[float, ...]
    rate_limit_rad_s: float
    position_limit_rad: float | None  # None: scheduled on calibrated airspeed (rudder)

    @property
    def fastest_pole_rad_s(self) -> float:
        return float(np.max(np.abs(np.roots(self.denominator))))


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(x) for x in text.split())


@functools.lru_cache(maxsize=None)
def actuator_specs(rudder_variant: str = "thesis") -> dict[str, ActuatorSpec]:
    """The three actuators of the packaged data (read once per process and variant; do not modify)."""
    if rudder_variant not in RUDDER_VARIANTS:
        raise HarnessError(
            f"Unknown rudder actuator variant '{rudder_variant}'; accepted: {', '.join(RUDDER_VARIANTS)}."
        )
    table = read_actuators()
    specs = {}
    for surface in SURFACES:
        row = table.loc[(surface, rudder_variant if surface == "rudder" else "thesis")]
        limit = row["position_limit_deg"].strip()
        specs[surface] = ActuatorSpec(
            surface=surface,
            numerator=_floats(row["numerator"]),
            denominator=_floats(row["denominator"]),
            rate_limit_rad_s=float(row["rate_limit_deg_s"]) * RAD_PER_DEG,
            position_limit_rad=float(limit) * RAD_PER_DEG if limit else None,
        )
    return specs


def max_step_s(specs: dict[str, ActuatorSpec]) -> float:
    """Largest step that still resolves the fastest actuator pole (omega * dt <= 1).

    At omega * dt = 1 the bilinear transform warps that pole's frequency by 9%.
    """
    return 1.0 / max(spec.fastest_pole_rad_s for spec in specs.values())


class Actuator:
    """One surface for N cases: clip command, transfer function, rate limit, position limit."""

    def __init__(self, spec: ActuatorSpec, dt_s: float, n_cases: int):
        self.spec = spec
        self._filter = TustinFilter(spec.numerator, spec.denominator, dt_s, n_cases)
        self._max_change_rad = spec.rate_limit_rad_s * dt_s
        self._rate_limited = np.zeros(n_cases)

    def reset(self, position_rad: np.ndarray) -> None:
        self._filter.reset(position_rad)
        self._rate_limited = np.array(position_rad, dtype=float)

    def step(self, command_rad: np.ndarray, limit_rad: np.ndarray) -> np.ndarray:
        filtered = self._filter.step(clamp(command_rad, -limit_rad, limit_rad))
        change = clamp(filtered - self._rate_limited, -self._max_change_rad, self._max_change_rad)
        self._rate_limited = self._rate_limited + change
        return clamp(self._rate_limited, -limit_rad, limit_rad)


class RudderLimitSchedule:
    """Rudder position limit (rad) on calibrated airspeed (kt); the table is flagged secondary-sourced."""

    def __init__(self):
        self.vc_kts, self.limit_rad = read_rudder_limit_schedule()

    def __call__(self, vc_kts: np.ndarray) -> np.ndarray:
        return np.interp(vc_kts, self.vc_kts, self.limit_rad)


ACTUATOR_MODELS = ("thesis", "ideal")


class ActuatorBank:
    """Elevator, aileron and rudder of N cases, stepped together once per simulation step.

    ``model="ideal"`` makes every surface follow its command at once, without limits: for tests of
    control laws against their desired dynamics (the thesis's inversions ignore the actuators).
    """

    def __init__(self, dt_s: float, n_cases: int, rudder_variant: str = "thesis", model: str = "thesis"):
        self.ideal = model == "ideal"
        self.specs = actuator_specs(rudder_variant)
        self.rudder_limit = RudderLimitSchedule()
        self._actuators = [Actuator(self.specs[s], dt_s, n_cases) for s in SURFACES]
        self._fixed_limits = [
            np.full(n_cases, self.specs[s].position_limit_rad) for s in ("elevator", "aileron")
        ]

    def reset(self, positions: Surfaces) -> None:
        for actuator, position in zip(self._actuators, positions):
            actuator.reset(np.asarray(position, dtype=float))

    def limits(self, vc_kts: np.ndarray) -> Surfaces:
        return Surfaces(self._fixed_limits[0], self._fixed_limits[1], self.rudder_limit(vc_kts))

    def step(self, commands: Surfaces, vc_kts: np.ndarray) -> Surfaces:
        if self.ideal:
            return commands
        limits = self.limits(vc_kts)
        return Surfaces(*(a.step(c, lim) for a, c, lim in zip(self._actuators, commands, limits)))
