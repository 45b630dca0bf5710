"""The thesis's coupled nonlinear equations of motion, (6.21) and (6.22), batch-first.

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

from harness.plant.aircraft_data import TABLE_QUANTITIES

EQUATION_VARIANTS = ("thesis", "full")
# the default everywhere: it reproduces CR-2144's printed modes and is what the JSBSim twin computes
DEFAULT_EQUATIONS = "full"
STATE_NAMES = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "altitude")
N_STATES = len(STATE_NAMES)
# named rows of the state vector: x[THETA] rather than x[7]
U, V, W, P, Q, R, PHI, THETA, PSI, ALTITUDE = range(N_STATES)
_ROW = {name: i for i, name in enumerate(TABLE_QUANTITIES)}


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


class StepTerms:
    """What stays fixed over the four RK4 stages of a step: the looked-up derivatives, the control
    terms (derivative times deflection) and 1 - Zwdot, each of shape (N,)."""

    def __init__(self, coefficients, surfaces):
        c = coefficients
        de, da, dr = surfaces
        for name in ("Zu", "Zw", "Zq", "Xu", "Xw", "Mu", "Mw", "Mwdot", "Mq", "Ybeta", "Lbeta_p", "Lp_p", "Lr_p",
                     "Nbeta_p", "Np_p", "Nr_p"):
            setattr(self, name, c[_ROW[name]])
        self.one_minus_zwdot = 1.0 - c[_ROW["Zwdot"]]
        self.z_de, self.x_de, self.m_de = c[_ROW["Zde"]] * de, c[_ROW["Xde"]] * de, c[_ROW["Mde"]] * de
        self.y_da, self.y_dr = c[_ROW["Yda"]] * da, c[_ROW["Ydr"]] * dr
        self.l_da, self.l_dr = c[_ROW["Lda_p"]] * da, c[_ROW["Ldr_p"]] * dr
        self.n_da, self.n_dr = c[_ROW["Nda_p"]] * da, c[_ROW["Ndr_p"]] * dr


def state_rates(x, coefficients, surfaces, ref: ReferenceArrays, gravity_fps2, variant: str, gust=None):
    """Time derivative of the state, the body-axis w-dot (ft/s^2) and the load factor nz (g).

    ``gust`` (u, v, w gust velocities, ft/s, body axes) moves the air: the derivative terms act on the
    velocities relative to the air, the kinematics on the inertial ones (gust rates are neglected).

    ``coefficients`` is the (n_quantities, N) lookup of the schedule at the current Mach and
    altitude; ``surfaces`` the (elevator, aileron, rudder) deflections from trim (rad).
    """
    return stage_rates(x, StepTerms(coefficients, surfaces), ref, gravity_fps2, variant, gust, load_factor=True)


def stage_rates(x, terms: StepTerms, ref: ReferenceArrays, gravity_fps2, variant: str, gust=None,
                load_factor: bool = False):
    """state_rates with the step's fixed terms given: the rates alone, or (with ``load_factor``) the rates,
    w-dot and nz."""
    u, v, w, p, q, r, phi, theta, psi, altitude = x
    c = terms
    g = gravity_fps2
    big_u = ref.u0_fps + u
    big_w = ref.w0_fps + w
    if gust is None:
        u_air, v_air, w_air = u, v, w
    else:
        u_air, v_air, w_air = u - gust[0], v - gust[1], w - gust[2]
    beta = np.arctan2(v_air, np.sqrt((ref.u0_fps + u_air) ** 2 + (ref.w0_fps + w_air) ** 2))
    cos0, sin0 = ref.cos_theta0, ref.sin_theta0
    sin_theta, cos_theta = np.sin(theta), np.cos(theta)
    sin_phi, cos_phi = np.sin(phi), np.cos(phi)

    if variant == "thesis":
        g_dtheta = g * (theta - ref.theta0_rad)
        gx = -g_dtheta * cos0
        gz = -g_dtheta * sin0
        gy = g * (phi * cos0 + psi * sin0)
        phi_dot = p + r * ref.tan_theta0
        theta_dot = q
        psi_dot = r / cos0
    else:
        gx = -g * (sin_theta - sin0)
        gz = g * (cos_theta * cos_phi - cos0)
        gy = g * cos_theta * sin_phi
        q_sin_r_cos = q * sin_phi + r * cos_phi
        phi_dot = p + q_sin_r_cos * sin_theta / cos_theta
        theta_dot = q * cos_phi - r * sin_phi
        psi_dot = q_sin_r_cos / cos_theta

    # thesis (6.21), w-dot solved for the implicit Zwdot term
    w_dot = (c.Zu * u_air + c.Zw * w_air + (c.Zq + big_u) * q - p * v + c.z_de + gz) / c.one_minus_zwdot
    u_dot = c.Xu * u_air + c.Xw * w_air + c.x_de - q * big_w + r * v + gx
    q_dot = (
        c.Mu * u_air + c.Mw * w_air + c.Mwdot * w_dot + c.Mq * q
        + c.m_de + ref.q_pr * p * r + ref.q_rr_pp * (r * r - p * p)
    )
    # thesis (6.22), with the primed lateral derivatives on beta (6.23)-(6.25)
    v_dot = c.Ybeta * beta + c.y_da + c.y_dr + p * big_w - r * big_u + gy
    p_dot = c.Lbeta_p * beta + c.Lp_p * p + c.Lr_p * r + c.l_da + c.l_dr + ref.p_pq * p * q + ref.p_qr * q * r
    r_dot = c.Nbeta_p * beta + c.Np_p * p + c.Nr_p * r + c.n_da + c.n_dr + ref.r_pq * p * q + ref.r_qr * q * r
    altitude_dot = big_u * sin_theta - (v * sin_phi + big_w * cos_phi) * cos_theta
    rates = np.array([u_dot, v_dot, w_dot, p_dot, q_dot, r_dot, phi_dot, theta_dot, psi_dot, altitude_dot])
    if not load_factor:
        return rates
    # load factor along -z: minus the aerodynamic specific force (nominal -g cos(theta0) plus the
    # perturbation), over g; cos(theta0) in level trim
    z_specific_force = w_dot - big_u * q + p * v - gz - g * cos0
    return rates, w_dot, -z_specific_force / g
