"""The thesis's coupled nonlinear equations of motion, (6.21) and (6.22): what they are, the state's rows,
the per-case reference. The equations are computed once, in compiled per-case code
(harness.plant.kernels.airframe_rates); ``state_rates`` runs it over arrays of cases.

State rows (each of shape (N,)): u, v, w perturbations of the body-axis velocity from the reference
(U = U0 + u, V = v, W = W0 + w, ft/s); p, q, r body rates (rad/s); phi, theta, psi Euler angles
(rad, theta total, so theta - theta0 is the perturbation); altitude (ft).

Normalised American derivatives (CR-2144, body axes): forces per unit mass, moments per unit
inertia, lateral moments primed. Zwdot and Mwdot make the w equation implicit; it is solved exactly
by dividing by (1 - Zwdot). Side force and the primed lateral moments are taken on sideslip
beta = atan2(V, sqrt(U^2 + W^2)), which linearises to the thesis's v / V_TO.

Two variants of gravity and Euler kinematics:

- ``full`` (default): gravity resolved exactly, -g sin(theta) + g sin(theta0), g cos(theta) sin(phi),
  g cos(theta) cos(phi) - g cos(theta0) (the nominal forces of (6.19) balance trim gravity), and
  the full Euler kinematics. Linearised, it gives CR-2144's printed modes (Tables IX-5, IX-9), and it is
  what the JSBSim twin computes.
- ``thesis``, exactly as printed in (6.21)-(6.22): gravity -g(theta - theta0) cos(theta0) in u-dot,
  -g(theta - theta0) sin(theta0) in w-dot, g phi cos(theta0) + g psi sin(theta0) in v-dot;
  theta-dot = q, phi-dot = p + r tan(theta0), psi-dot = r / cos(theta0). The psi term couples the
  heading into the side force: the spiral and the Dutch roll move away from CR-2144's (the heading
  root itself stays at zero).

Both keep the nonlinear velocity coupling (r v - q w, q u - p v, p w - r u) and the inertia coupling
of the moment equations, and both integrate altitude exactly:
h-dot = U sin(theta) - V sin(phi) cos(theta) - W cos(phi) cos(theta).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.errors import HarnessError

EQUATION_VARIANTS = ("thesis", "full")
# the default everywhere: it reproduces CR-2144's printed modes and is what the JSBSim twin computes
DEFAULT_EQUATIONS = "full"
STATE_NAMES = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "altitude")
N_STATES = len(STATE_NAMES)
# named rows of the state vector: x[THETA] rather than x[7]
U, V, W, P, Q, R, PHI, THETA, PSI, ALTITUDE = range(N_STATES)


@dataclass(frozen=True)
class ReferenceArrays:
    """Per-case reference condition and inertia-coupling constants, each of shape (N,)."""

    u0_fps: np.ndarray
    w0_fps: np.ndarray
    theta0_rad: np.ndarray
    cos_theta0: np.ndarray
    sin_theta0: np.ndarray
    tan_theta0: np.ndarray
    # thesis (6.22): p-dot and r-dot coupling, over Gamma = Ix Iz - Ixz^2
    p_pq: np.ndarray  # Ixz (Ix - Iy + Iz) / Gamma
    p_qr: np.ndarray  # (Iz (Iy - Iz) - Ixz^2) / Gamma
    r_pq: np.ndarray  # (Ix (Ix - Iy) + Ixz^2) / Gamma
    r_qr: np.ndarray  # -Ixz (Ix - Iy + Iz) / Gamma
    # thesis (6.21): q-dot coupling, ((Iz - Ix) p r + Ixz (r^2 - p^2)) / Iy
    q_pr: np.ndarray
    q_rr_pp: np.ndarray

    @classmethod
    def from_references(cls, references) -> "ReferenceArrays":
        """One column per reference condition (harness.flight_points.ReferenceCondition): the trim of each case."""
        def column(name):
            return np.array([getattr(r, name) for r in references], dtype=float)

        return cls.from_inertias(*(column(name) for name in ("u_fps", "w_fps", "theta_rad", "Ix_slugft2", "Iy_slugft2",
                                                             "Iz_slugft2", "Ixz_slugft2")))

    @classmethod
    def from_inertias(cls, u0, w0, theta0, ix, iy, iz, ixz) -> "ReferenceArrays":
        gamma = ix * iz - ixz**2
        return cls(
            u0_fps=u0, w0_fps=w0, theta0_rad=theta0,
            cos_theta0=np.cos(theta0), sin_theta0=np.sin(theta0), tan_theta0=np.tan(theta0),
            p_pq=ixz * (ix - iy + iz) / gamma,
            p_qr=(iz * (iy - iz) - ixz**2) / gamma,
            r_pq=(ix * (ix - iy) + ixz**2) / gamma,
            r_qr=-ixz * (ix - iy + iz) / gamma,
            q_pr=(iz - ix) / iy,
            q_rr_pp=ixz / iy,
        )

    def packed(self) -> np.ndarray:
        """The reference of every case as one row of the compiled kernels' layout, shape (N, 12)
        (harness.plant.kernels, REF_U0 ...)."""
        return np.ascontiguousarray(np.column_stack([
            self.u0_fps, self.w0_fps, self.theta0_rad, self.cos_theta0, self.sin_theta0, self.tan_theta0,
            self.p_pq, self.p_qr, self.r_pq, self.r_qr, self.q_pr, self.q_rr_pp,
        ]), dtype=float)


def state_rates(x, coefficients, surfaces, ref: ReferenceArrays, gravity_fps2, variant: str, gust=None):
    """Time derivative of the airframe state, the body-axis w-dot (ft/s^2) and the load factor nz (g), for
    arrays of N cases: the compiled harness.plant.kernels.airframe_rates, case by case.

    ``x`` is (10, N) in the rows above; ``coefficients`` the (n_quantities, N) lookup of the schedule
    (harness.plant.aircraft_data.TABLE_QUANTITIES, derivatives first); ``surfaces`` the (elevator,
    aileron, rudder) deflections from trim (rad); ``gust`` (u, v, w gust velocities, ft/s, body axes)
    moves the air.
    """
    from harness.plant.kernels import N_COEFFICIENTS, airframe_rates_batch  # compiles on first use

    x = np.ascontiguousarray(x, dtype=float)
    n = x.shape[1]
    surfaces = np.array([np.broadcast_to(np.asarray(s, dtype=float), (n,)) for s in surfaces])
    gusts = np.zeros((3, n)) if gust is None else np.array([np.broadcast_to(np.asarray(g, dtype=float), (n,)) for g in gust])
    coefficients = np.ascontiguousarray(np.asarray(coefficients, dtype=float)[:N_COEFFICIENTS])
    g = np.ascontiguousarray(np.broadcast_to(np.asarray(gravity_fps2, dtype=float), (n,)))
    rates, w_dot, nz = np.empty((N_STATES, n)), np.empty(n), np.empty(n)
    airframe_rates_batch(x, coefficients, surfaces, gusts, ref.packed(), g, check_variant(variant) == "full",
                         rates, w_dot, nz)
    return rates, w_dot, nz


def check_variant(variant: str) -> str:
    """The variant, refused in one sentence when it is not one of EQUATION_VARIANTS."""
    if variant not in EQUATION_VARIANTS:
        raise HarnessError(f"Unknown equations '{variant}'; accepted: {', '.join(EQUATION_VARIANTS)}.")
    return variant
