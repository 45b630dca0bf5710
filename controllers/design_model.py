"""What a controller knows of the aircraft: the derivatives and trim at its design point.

The thesis designs every law at one point (cruise, section 7.6) with the derivatives held there;
the plant's derivatives then drift away from them as Mach and altitude change, which is the
uncertainty the laws must cope with. A design point is a named flight point or ``MACH/ALTITUDE_FT``.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from harness.plant.aircraft_data import default_schedule
from harness.plant.atmosphere import gravity_fps2
from harness.flight_points import FlightPoint, parse_point, reference_condition
from harness.state import State


def design_point(text: str) -> FlightPoint:
    """A named point (``cruise``, ``FC8``) or ``MACH/ALTITUDE_FT`` inside the data envelope."""
    return parse_point(text)


class DesignModel:
    """Derivatives, trim and inertia-coupling constants at one design point (plain floats), or at one
    design point per case (arrays of shape (N,), each case's numbers exactly those of its point alone)."""

    def __init__(self, point: FlightPoint | tuple[FlightPoint, ...]):
        self.point = point
        points = point if isinstance(point, tuple) else (point,)
        references = [reference_condition(p) for p in points]
        schedule = default_schedule()
        values = schedule.lookup([p.mach for p in points], [p.altitude_ft for p in points])

        def per_case(numbers):
            return np.array(numbers) if isinstance(point, tuple) else numbers[0]

        self.d = {name: per_case([float(x) for x in row]) for name, row in zip(schedule.quantities, values)}
        self.u0_fps = per_case([r.u_fps for r in references])
        self.theta0_rad = per_case([r.theta_rad for r in references])
        self.mach = per_case([p.mach for p in points])
        self.g_sin_theta0_fps2 = per_case([float(gravity_fps2(p.altitude_ft)) * math.sin(r.theta_rad)
                                           for p, r in zip(points, references)])
        ix, iy, iz, ixz = (self.d[k] for k in ("Ix_slugft2", "Iy_slugft2", "Iz_slugft2", "Ixz_slugft2"))
        gamma = ix * iz - ixz**2
        # thesis (6.21)-(6.22): the inertia-coupling terms of q-dot, p-dot and r-dot
        self.q_pr, self.q_rr_pp = (iz - ix) / iy, ixz / iy
        self.p_pq, self.p_qr = ixz * (ix - iy + iz) / gamma, (iz * (iy - iz) - ixz**2) / gamma
        self.r_pq, self.r_qr = (ix * (ix - iy) + ixz**2) / gamma, -ixz * (ix - iy + iz) / gamma

    # -- longitudinal, thesis (7.4): q-dot = f_q + Mde de ------------------------------------------
    def f_q(self, state: State) -> np.ndarray:
        d = self.d
        p, r = state.p_rad_s, state.r_rad_s
        return (d["Mu"] * state.u_pert_fps + d["Mwdot"] * state.wdot_fps2 + d["Mw"] * state.w_pert_fps
                + d["Mq"] * state.q_rad_s + self.q_pr * p * r + self.q_rr_pp * (r * r - p * p))

    @property
    def g_q(self) -> float:
        return self.d["Mde"]

    # -- the same with w-dot eliminated, thesis (8.24) / (9.31) ---------------------------------------
    @property
    def a44(self) -> float:
        """q-dot per q of the reduced model: Mq + Mwdot (Zq + U0) / (1 - Zwdot)."""
        d = self.d
        return d["Mq"] + d["Mwdot"] * (d["Zq"] + self.u0_fps) / (1.0 - d["Zwdot"])

    @property
    def g_q_reduced(self) -> float:
        """q-dot per elevator of the reduced model: Mde + Mwdot Zde / (1 - Zwdot)."""
        d = self.d
        return d["Mde"] + d["Mwdot"] * d["Zde"] / (1.0 - d["Zwdot"])

    def f_x1(self, state: State) -> np.ndarray:
        """f*(x1) of (9.31): the u, w and theta terms of the reduced q-dot equation."""
        d = self.d
        k = d["Mwdot"] / (1.0 - d["Zwdot"])
        return ((d["Mu"] + k * d["Zu"]) * state.u_pert_fps + (d["Mw"] + k * d["Zw"]) * state.w_pert_fps
                - k * self.g_sin_theta0_fps2 * state.theta_pert_rad)

    # -- lateral, thesis (7.4): [p-dot, r-dot] = f + G [da, dr] ---------------------------------------
    def f_pr(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        d = self.d
        p, q, r, beta = state.p_rad_s, state.q_rad_s, state.r_rad_s, state.beta_rad
        f_p = d["Lbeta_p"] * beta + d["Lp_p"] * p + d["Lr_p"] * r + self.p_pq * p * q + self.p_qr * q * r
        f_r = d["Nbeta_p"] * beta + d["Np_p"] * p + d["Nr_p"] * r + self.r_pq * p * q + self.r_qr * q * r
        return f_p, f_r

    @property
    def g_lateral(self) -> np.ndarray:
        """G of (7.4): (2, 2), or (2, 2, N) with one design point per case."""
        d = self.d
        return np.array([[d["Lda_p"], d["Ldr_p"]], [d["Nda_p"], d["Ndr_p"]]])


@lru_cache(maxsize=64)
def design_model(text: str | tuple[str, ...]) -> DesignModel:
    """The design model at a point given as text, or at one point per case (a tuple of texts)."""
    if isinstance(text, tuple):
        return DesignModel(tuple(design_point(t) for t in text))
    return DesignModel(design_point(text))
