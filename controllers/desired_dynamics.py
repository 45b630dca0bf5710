"""Desired dynamics of the NDI laws (thesis sections 6.5 and 7.5) and the command reference model.

Each gives the desired rate of change v of a controlled rate y (q, p or r) from its command y_c,
for N cases at once, in discrete time at the controller's step dt (integrals and filters advance by
exact zero-order-hold steps):

- P (6.41), (7.18):        v = Kp (y_c - y)                      -> y / y_c = Kp / (s + Kp)
- PI (6.43), (7.19):       v = Kp e + Ki int e dt                -> (Kp s + Ki) / (s^2 + Kp s + Ki)
- RQ (6.45), (7.20):       v = K_RQ / (s + b) e                  -> K_RQ / (s^2 + b s + K_RQ)
- tracking (6.8), (7.21):  v = y_c' + k (y_c - y)                -> e' + k e = 0
- none (Figs 7.3-7.5):     v = y_c, the inversion alone          -> y / y_c = 1 / s
with e = y_c - y. Without a reference model y_c' of a step is zero, and tracking equals P.
"""

from __future__ import annotations

import math

import numpy as np

class DesiredDynamics:
    """One channel's desired dynamics of one kind, with its gains."""

    def __init__(self, kind: str, gains: dict[str, float]):
        self.kind = kind
        self.gains = gains

    def reset(self, n_cases: int, dt_s: float) -> None:
        self.dt_s = dt_s
        self.memory = np.zeros(n_cases)  # integral of e (PI) or the RQ filter's output
        if self.kind == "rq":
            b = self.gains["b"]
            self._decay = np.exp(-b * dt_s) if np.ndim(b) else math.exp(-b * dt_s)
            self._gain = (1.0 - self._decay) / b * self.gains["K_RQ"]

    def __call__(self, y_cmd, y_cmd_dot, y) -> np.ndarray:
        """v at this step; the internal state then advances by one step."""
        e = y_cmd - y
        g = self.gains
        if self.kind == "none":
            return np.broadcast_to(y_cmd, np.shape(y)).astype(float)
        if self.kind == "p":
            return g["Kp"] * e
        if self.kind == "tracking":
            return y_cmd_dot + g["k"] * e
        if self.kind == "pi":
            v = g["Kp"] * e + g["Ki"] * self.memory
            self.memory = self.memory + e * self.dt_s
            return v
        v = self.memory.copy()
        self.memory = self._decay * self.memory + self._gain * e
        return v


class ReferenceModel:
    """omega^2 / (s^2 + 2 zeta omega s + omega^2) on the command, thesis (7.24) (64 / (s^2 + 16 s + 64)).

    Gives the filtered command and its rate; exact zero-order-hold discretisation.
    """

    def __init__(self, omega_rad_s: float, zeta: float):
        self.a = np.array([[0.0, 1.0], [-omega_rad_s**2, -2.0 * zeta * omega_rad_s]])
        self.b = np.array([0.0, omega_rad_s**2])

    def reset(self, n_cases: int, dt_s: float, initial: np.ndarray) -> None:
        from scipy.linalg import expm  # imported here: listing the controllers starts without scipy

        block = np.zeros((3, 3))
        block[:2, :2], block[:2, 2] = self.a * dt_s, self.b * dt_s
        discrete = expm(block)
        self._ad, self._bd = discrete[:2, :2], discrete[:2, 2]
        self.x = np.vstack([initial, np.zeros(n_cases)])

    def __call__(self, command) -> tuple[np.ndarray, np.ndarray]:
        y, y_dot = self.x[0].copy(), self.x[1].copy()
        self.x = self._ad @ self.x + np.outer(self._bd, np.broadcast_to(command, self.x.shape[1]))
        return y, y_dot
