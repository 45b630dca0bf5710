"""Internal dynamics of the NDI inversions (thesis section 7.4, Appendix B), computed from the data.

With the controlled outputs held at zero, what is left of the linear model moves on its own: the
zero dynamics. Their eigenvalues are the invariant zeros of the square system (A, B, C, 0): the finite
generalised eigenvalues of the Rosenbrock pencil [[A, B], [C, 0]] against [[I, 0], [0, 0]].

- longitudinal: states [u w q theta] (with Mwdot, unlike the thesis's simplified (7.5)), output q,
  input elevator;
- lateral: states [v p r phi psi], outputs p and r, inputs aileron and rudder.

Holding q = 0 leaves theta constant, and holding p = r = 0 leaves phi and psi constant: each of those
is a zero eigenvalue of the zero dynamics, whatever the derivatives (marginal, not asymptotic,
stability). ``stable`` asks for every other eigenvalue strictly in the left half-plane.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eig

from harness.flight_points import FlightPoint
from harness.linear import LinearModel, linearise

ZERO_TOLERANCE = 1e-7


def invariant_zeros(model: LinearModel, outputs: tuple[str, ...]) -> np.ndarray:
    n, m = model.a.shape[0], model.b.shape[1]
    c = np.zeros((len(outputs), n))
    for row, name in enumerate(outputs):
        c[row, model.states.index(name)] = 1.0
    pencil_a = np.block([[model.a, model.b], [c, np.zeros((len(outputs), m))]])
    pencil_b = np.block([[np.eye(n), np.zeros((n, m))], [np.zeros((len(outputs), n + m))]])
    values = eig(pencil_a, pencil_b, right=False)
    return np.sort_complex(values[np.isfinite(values)])


def _verdict(values: np.ndarray) -> dict:
    at_origin = np.abs(values) < ZERO_TOLERANCE
    others = values[~at_origin]
    return {
        "eigenvalues": [[float(v.real), float(v.imag)] for v in values],
        "zeros_at_origin": int(at_origin.sum()),
        "max_real_part_1_s": float(others.real.max()) if len(others) else None,
        "stable": bool(np.all(others.real < -ZERO_TOLERANCE)),
    }


def zero_dynamics(point: FlightPoint) -> dict:
    longitudinal, lateral = linearise(point)
    return {
        "longitudinal": _verdict(invariant_zeros(longitudinal, ("q_rad_s",))),
        "lateral": _verdict(invariant_zeros(lateral, ("p_rad_s", "r_rad_s"))),
    }
