"""LQR pitch-rate control with integral action, designed with python-control at the design point.

Not a law of the thesis: an example of an outside controller. The design model is the short-period
part of the harness's own linearisation of the plant at the design point, states [w q], plus the
integral of the pitch-rate error eps' = q - q_c (with theta as well, eps - theta would be an
uncontrollable integrator); the gain minimises the integral of q_weight q^2 + integral_weight eps^2 + de^2
(and a small weight on w). The law: de = -K [w q eps] (w a perturbation from trim).
"""

from __future__ import annotations

import control
import numpy as np

from controllers.base import Controller, Parameter
from controllers.design_model import design_point
from harness.state import Surfaces
from harness.linear import linearise


class LQRPitchRate(Controller):
    name = "lqr-pitch"
    description = "LQR pitch-rate control with integral action (python-control), an outside example"
    equations = "none (not in the thesis)"
    parameters = {
        "design_point": Parameter("cruise", "design point: a point name or MACH/ALTITUDE_FT"),
        "q_weight": Parameter(20.0, "weight on pitch rate, per (rad/s)^2", positive=True),
        "integral_weight": Parameter(400.0, "weight on the integral of the pitch-rate error, per rad^2", positive=True),
    }

    def __init__(self, **params):
        super().__init__(**params)
        model = linearise(design_point(self.params["design_point"]))[0]
        a = np.zeros((3, 3))
        a[:2, :2] = model.a[1:3, 1:3]  # [w q] rows and columns of [u w q theta]
        a[2, 1] = 1.0  # eps' = q - q_c
        b = np.vstack([model.b[1:3], [[0.0]]])
        weights = np.diag([1e-6, self.params["q_weight"], self.params["integral_weight"]])
        gain, _, _ = control.lqr(a, b, weights, np.eye(1))
        self.gain = np.asarray(gain)[0]

    def reset(self, state, dt_s):
        self.dt_s = dt_s
        self.integral = np.zeros(state.n_cases)

    def update(self, t_s, state, command):
        k = self.gain
        elevator = -(k[0] * state.w_pert_fps + k[1] * state.q_rad_s + k[2] * self.integral)
        self.integral = self.integral + (state.q_rad_s - command.q_cmd_rad_s) * self.dt_s
        zeros = np.zeros(state.n_cases)
        return Surfaces(elevator, zeros, zeros)
