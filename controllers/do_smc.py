"""Disturbance-observer sliding-mode control (thesis section 9.5).

The design point's reduced pitch model (9.31), w-dot eliminated: q-dot = a44 q + g* de + f*(x1) + d,
with the mismatch d = delta_f + delta_g de treated as a constant disturbance. The observer (9.32):

    q_hat' = a44 q_hat + g* de + f*(x1) + d_hat + K1 (q - q_hat),     d_hat' = K2 (q - q_hat)

has error dynamics s^2 - (a44 - K1) s + K2 (9.33): natural frequency sqrt(K2) and damping
(K1 - a44) / (2 sqrt(K2)). The thesis's (9.37)-(9.38) print omega_n = 2 sqrt(K2) = 10 and
zeta = 0.55 for K1 = 5, K2 = 25, a44 = -0.5; its own (9.33) gives omega_n = 5 rad/s and zeta = 0.55
(docs/controllers.md). Gains violating (9.35) (K1 > a44 and (a44 - K1)^2 - 4 K2 < 0) are refused. The law (9.39),
(9.44): de = (q_d' - f* - k sat(e / delta) - kp e - d_hat) / g*, with f* = a44 q + f*(x1).
The observer is advanced by forward Euler at the controller step and uses the measured elevator.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.base import Parameter
from controllers.ndi import DESIGN_POINT
from controllers.smc import BOUNDARY_LAYER, SlidingModePitch
from harness.errors import HarnessError
from harness.state import State


def observer_modes(a44: float, k1: float, k2: float) -> dict[str, float]:
    """Natural frequency (rad/s) and damping of the observer error dynamics (9.33)."""
    return {"omega_rad_s": math.sqrt(k2), "zeta": (k1 - a44) / (2.0 * math.sqrt(k2))}


def check_observer_gains(a44, k1, k2) -> None:
    """Refuse gains that violate (9.35) (numbers, or one per case: the first case that violates it)."""
    a44, k1, k2 = np.broadcast_arrays(np.asarray(a44, float), np.asarray(k1, float), np.asarray(k2, float))
    bad = ~((k1 > a44) & ((a44 - k1) ** 2 - 4.0 * k2 < 0.0))
    if bad.any():
        a44, k1, k2 = (float(np.ravel(x)[np.argmax(np.ravel(bad))]) for x in (a44, k1, k2))
        raise HarnessError(
            f"Observer gains K1={k1:g}, K2={k2:g} violate (9.35) at the design point (a44 = {a44:.4g}): "
            f"K1 must exceed a44 and (a44 - K1)^2 - 4 K2 must be negative."
        )


class DisturbanceObserver:
    """The observer (9.32) for N cases."""

    def __init__(self, a44: float, g_star: float, k1: float, k2: float):
        check_observer_gains(a44, k1, k2)
        self.a44, self.g_star, self.k1, self.k2 = a44, g_star, k1, k2

    def reset(self, q: np.ndarray, dt_s: float) -> None:
        self.dt_s = dt_s
        self.q_hat = np.array(q, dtype=float)
        self.d_hat = np.zeros_like(self.q_hat)

    def step(self, q: np.ndarray, elevator: np.ndarray, f_x1: np.ndarray) -> None:
        q_tilde = q - self.q_hat
        q_hat_dot = self.a44 * self.q_hat + self.g_star * elevator + f_x1 + self.d_hat + self.k1 * q_tilde
        self.d_hat = self.d_hat + self.dt_s * self.k2 * q_tilde
        self.q_hat = self.q_hat + self.dt_s * q_hat_dot


class DOSMC(SlidingModePitch):
    name = "do-smc"
    description = "sliding mode with a disturbance observer, boundary layer"
    equations = "(9.31)-(9.43)"
    parameters = {
        "design_point": DESIGN_POINT,
        "k": Parameter(0.005, "switching gain k, rad/s^2 (section 9.5)", positive=True),
        "delta": BOUNDARY_LAYER,
        "K1": Parameter(5.0, "observer gain K1, 1/s (9.38)", positive=True),
        "K2": Parameter(25.0, "observer gain K2, 1/s^2 (9.38)", positive=True),
    }

    def __init__(self, **params):
        super().__init__(**params)
        self.observer = DisturbanceObserver(self.model.a44, self.model.g_q_reduced, self.params["K1"],
                                            self.params["K2"])

    def reset(self, state: State, dt_s: float) -> None:
        super().reset(state, dt_s)
        self.observer.reset(state.q_rad_s, dt_s)

    def f_star(self, state: State) -> np.ndarray:
        """Nominal q-dot of the reduced model (9.31) without the elevator term."""
        return self.model.a44 * state.q_rad_s + self.model.f_x1(state)

    def g_star(self) -> float:
        return self.model.g_q_reduced

    def extra_terms(self, state: State) -> np.ndarray:
        # the observer sees the elevator that acted over the last step
        self.observer.step(state.q_rad_s, state.elevator_rad, self.model.f_x1(state))
        return self.observer.d_hat

    def nominal_q_dot(self, state: State) -> np.ndarray:
        """The design model's q-dot for the state and its elevator: the truth minus it is d."""
        return self.f_star(state) + self.g_star() * state.elevator_rad

    def signals(self) -> dict[str, np.ndarray]:
        return {**super().signals(), "disturbance_estimate_rad_s2": self.observer.d_hat.copy()}


class DOSMCP(DOSMC):
    name = "do-smc-p"
    description = "disturbance-observer sliding mode with a proportional term"
    equations = "(9.31)-(9.44)"
    proportional = True
    parameters = {**DOSMC.parameters,
                  "kp": Parameter(1.5, "proportional gain kp, 1/s (9.44)", positive=True)}


DO_SMC_CONTROLLERS = [DOSMC, DOSMCP]
