"""Surface actuators of the thesis (section 7.2, (7.1)-(7.3), Table 7.1): their data and their continuous model.

Each surface, in order, as the thesis's Simulink model and the JSBSim twin have it: the command clipped to
the position limit, the transfer function, the 60 deg/s rate limit, the position limit (the rudder's
scheduled on calibrated airspeed). The native plant integrates them as differential equations beside the
airframe's (harness.plant.kernels): the transfer function in state-space form, and the rate limit as a
limited follower z of the transfer function's output y,

    dz/dt = clamp(dy/dt + K (y - z), -rate limit, +rate limit),    surface = clamp(z, -limit, +limit),

which is y itself while the rate limit is not reached and moves at the limit while it is; K
(FOLLOWER_GAIN_RAD_S) is how fast it rejoins y afterwards. Because the command is clipped first, z runs past
the position limit only by the filter's overshoot, while the surface sits on its stop. The JSBSim twin
(harness.jsbsim.model) has the same chain discretised as JSBSim's flight-control components are (Tustin
filters, a rate limiter on the previous output). Commands and positions are perturbations from the trim
deflection, in rad.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from harness.plant.aircraft_data import read_actuators
from harness.errors import HarnessError
from harness.state import Surfaces  # noqa: F401  re-exported: plug-ins and scripts import it from here
from harness.units import RAD_PER_DEG

SURFACES = ("elevator", "aileron", "rudder")
RUDDER_VARIANTS = ("thesis", "ferreres1999")
# how fast (rad/s) a rate-limited surface rejoins its transfer function's output once the limit lets go: a
# model constant, just below the rudder's fastest pole (51.3 rad/s) so that it allows every step those allow
FOLLOWER_GAIN_RAD_S = 50.0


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
    """Largest step that still resolves the fastest actuator pole and the rate limiter's follower
    (omega * dt <= 1: inside RK4's region of accuracy for the plant, and the JSBSim twin's Tustin filters
    warp that pole's frequency by no more than 9 %)."""
    return 1.0 / max(FOLLOWER_GAIN_RAD_S, *(spec.fastest_pole_rad_s for spec in specs.values()))


ACTUATOR_MODELS = ("thesis", "ideal")


def actuator_arrays(rudder_variant: str = "thesis") -> tuple[np.ndarray, ...]:
    """The three actuators as the compiled plant takes them: each transfer function in controllable canonical
    form (A (3, 3, 3), B (3, 3), C (3, 3), zero-padded to third order; y = C xi, no direct term), the rate
    limits (3,) in rad/s and the fixed position limits (3,) in rad (NaN: scheduled on calibrated airspeed)."""
    from scipy import signal  # imported here: commands that step no actuator start without it

    specs = actuator_specs(rudder_variant)
    a, b, c = np.zeros((3, 3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
    for s, surface in enumerate(SURFACES):
        spec = specs[surface]
        sa, sb, sc, sd = signal.tf2ss(spec.numerator, spec.denominator)
        if np.any(sd != 0.0):
            raise HarnessError(f"The {surface} actuator's transfer function is not strictly proper; the plant needs "
                               "its surface to follow the command through at least one integration.")
        order = len(sb)
        a[s, :order, :order], b[s, :order], c[s, :order] = sa, sb[:, 0], sc[0]
    rate = np.array([specs[s].rate_limit_rad_s for s in SURFACES])
    limit = np.array([np.nan if specs[s].position_limit_rad is None else specs[s].position_limit_rad for s in SURFACES])
    return a, b, c, rate, limit
