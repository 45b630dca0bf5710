"""Nonlinear dynamic inversion (thesis chapter 7): pitch rate, and roll and yaw rate together.

Longitudinal, thesis (7.4): de = (v - Mu u - Mwdot wdot - Mw w - Mq q - I(p, r) / Iy) / Mde with the
design point's derivatives and the measured state (u, w perturbations, the measured w-dot, and the
inertia coupling of (6.21)); v from one of the four desired dynamics. Lateral, thesis (7.4):
[da, dr] = G^-1 ([p-dot_des, r-dot_des] - f_p,r) with G the primed aileron and rudder derivatives.
An optional reference model (7.24) shapes the command first.
"""

from __future__ import annotations

import numpy as np

from controllers.base import Controller, Parameter
from controllers.design_model import design_model
from controllers.desired_dynamics import DesiredDynamics, ReferenceModel
from harness.state import Surfaces
from harness.state import Command, State

DESIGN_POINT = Parameter("cruise", "design point: a point name or MACH/ALTITUDE_FT (thesis section 7.6: cruise)")
REFERENCE_PARAMETERS = {
    "reference_model": Parameter(0.0, "1 to filter the command with the reference model (7.24), 0 not to",
                                 per_case=False),
    "ref_omega_rad_s": Parameter(8.0, "reference model natural frequency, rad/s (7.24)", positive=True,
                                 per_case=False),
    "ref_zeta": Parameter(1.0, "reference model damping ratio (7.24)", positive=True, per_case=False),
}
# gains of each kind of desired dynamics, and their thesis values: (7.18)-(7.21) for q,
# Table 7.4 for p and Table 7.5 for r
_GAIN_NAMES = {"p": ("Kp",), "pi": ("Kp", "Ki"), "rq": ("K_RQ", "b"), "tracking": ("k",), "none": ()}
DESIRED_DYNAMICS = ("p", "pi", "rq", "tracking")  # the thesis's four kinds (7.18)-(7.21)
THESIS_GAINS = {
    "q": {"p": (3.0,), "pi": (4.0, 4.0), "rq": (9.0, 4.2), "tracking": (3.0,), "none": ()},
    "p": {"p": (3.0,), "pi": (2.0, 2.0), "rq": (3.2, 4.0), "tracking": (3.0,)},
    "r": {"p": (3.0,), "pi": (2.0, 2.0), "rq": (9.0, 4.8), "tracking": (3.0,)},
}
_EQUATIONS = {"p": "(7.18)", "pi": "(7.19)", "rq": "(7.20)", "tracking": "(6.8), (7.21)",
              "none": "no outer loop, q-dot = q_c (Figs 7.3-7.5)"}


def gain_parameters(kind: str, channel: str, suffix: str) -> dict[str, Parameter]:
    return {
        f"{name}{suffix}": Parameter(value, f"{kind.upper()} desired dynamics gain {name} of {channel}",
                                     positive=True)
        for name, value in zip(_GAIN_NAMES[kind], THESIS_GAINS[channel][kind])
    }


class _CommandShaping:
    """The command as the desired dynamics see it: raw (rate zero), or through the reference model."""

    def __init__(self, params: dict):
        self.model = (ReferenceModel(params["ref_omega_rad_s"], params["ref_zeta"])
                      if params["reference_model"] else None)

    def reset(self, n_cases: int, dt_s: float) -> None:
        if self.model is not None:
            self.model.reset(n_cases, dt_s, np.zeros(n_cases))

    def __call__(self, command: float, n_cases: int) -> tuple[np.ndarray, np.ndarray]:
        if self.model is None:
            return np.full(n_cases, command), np.zeros(n_cases)
        return self.model(command)


class PitchRateNDI(Controller):
    """Pitch-rate NDI, thesis (7.4), with one kind of desired dynamics."""

    kind = "p"

    def __init__(self, **params):
        super().__init__(**params)
        self.model = design_model(self.params["design_point"])
        gains = {name: self.params[name] for name in _GAIN_NAMES[self.kind]}
        self.desired = DesiredDynamics(self.kind, gains)
        self.shaping = _CommandShaping(self.params)

    def reset(self, state: State, dt_s: float) -> None:
        self.desired.reset(state.n_cases, dt_s)
        self.shaping.reset(state.n_cases, dt_s)

    def update(self, t_s: float, state: State, command: Command) -> Surfaces:
        q_cmd, q_cmd_dot = self.shaping(command.q_cmd_rad_s, state.n_cases)
        v = self.desired(q_cmd, q_cmd_dot, state.q_rad_s)
        elevator = (v - self.model.f_q(state)) / self.model.g_q  # thesis (7.4)
        zeros = np.zeros(state.n_cases)
        self._q_cmd = q_cmd
        return Surfaces(elevator, zeros, zeros)

    def signals(self) -> dict[str, np.ndarray]:
        return {"q_ref_rad_s": self._q_cmd} if self.shaping.model is not None else {}


class LateralNDI(Controller):
    """Roll- and yaw-rate NDI, thesis (7.4), aileron and rudder together; gains of Tables 7.4, 7.5."""

    scenario = "p-step"

    kind = "p"

    def __init__(self, **params):
        super().__init__(**params)
        self.model = design_model(self.params["design_point"])
        g = self.model.g_lateral  # (2, 2), or (2, 2, N): one inverse per case
        self.g_inverse = np.linalg.inv(g) if g.ndim == 2 else np.moveaxis(np.linalg.inv(np.moveaxis(g, -1, 0)), 0, -1)
        self.channels = {}
        for channel in ("p", "r"):
            gains = {name: self.params[f"{name}_{channel}"] for name in _GAIN_NAMES[self.kind]}
            self.channels[channel] = (DesiredDynamics(self.kind, gains), _CommandShaping(self.params))

    def reset(self, state: State, dt_s: float) -> None:
        for desired, shaping in self.channels.values():
            desired.reset(state.n_cases, dt_s)
            shaping.reset(state.n_cases, dt_s)

    def update(self, t_s: float, state: State, command: Command) -> Surfaces:
        n = state.n_cases
        v = []
        for channel, measured, cmd in (("p", state.p_rad_s, command.p_cmd_rad_s),
                                       ("r", state.r_rad_s, command.r_cmd_rad_s)):
            desired, shaping = self.channels[channel]
            y_cmd, y_cmd_dot = shaping(cmd, n)
            v.append(desired(y_cmd, y_cmd_dot, measured))
        f_p, f_r = self.model.f_pr(state)
        g_inv, v_p, v_r = self.g_inverse, v[0] - f_p, v[1] - f_r
        aileron, rudder = g_inv[0, 0] * v_p + g_inv[0, 1] * v_r, g_inv[1, 0] * v_p + g_inv[1, 1] * v_r  # thesis (7.4)
        return Surfaces(np.zeros(n), aileron, rudder)


def _pitch_parameters(kind: str) -> dict[str, Parameter]:
    return {"design_point": DESIGN_POINT, **gain_parameters(kind, "q", ""), **REFERENCE_PARAMETERS}


def _lateral_parameters(kind: str) -> dict[str, Parameter]:
    return {"design_point": DESIGN_POINT, **gain_parameters(kind, "p", "_p"), **gain_parameters(kind, "r", "_r"),
            **REFERENCE_PARAMETERS}


def _named(class_name: str, base: type, name: str, kind: str, description: str, equations: str,
           parameters: dict) -> type:
    """One NDI law as a module-level class (importable and picklable by its name)."""
    cls = type(class_name, (base,), {"name": name, "kind": kind, "description": description,
                                     "equations": equations, "parameters": parameters})
    cls.__module__ = __name__
    return cls


def _pitch(class_name: str, kind: str) -> type:
    return _named(class_name, PitchRateNDI, f"ndi-{kind}", kind, f"pitch-rate NDI with {kind.upper()} desired dynamics",
                  f"(7.4), {_EQUATIONS[kind]}, reference model (7.24)", _pitch_parameters(kind))


def _lateral(class_name: str, kind: str) -> type:
    return _named(class_name, LateralNDI, f"ndi-lateral-{kind}", kind,
                  f"roll- and yaw-rate NDI with {kind.upper()} desired dynamics",
                  f"(7.4), {_EQUATIONS[kind]}, Tables 7.4 and 7.5", _lateral_parameters(kind))


PitchRateNDIP = _pitch("PitchRateNDIP", "p")
PitchRateNDIPI = _pitch("PitchRateNDIPI", "pi")
PitchRateNDIRQ = _pitch("PitchRateNDIRQ", "rq")
PitchRateNDITracking = _pitch("PitchRateNDITracking", "tracking")
PitchRateInversion = _named("PitchRateInversion", PitchRateNDI, "ndi-inversion", "none",
                            "pitch-rate inversion alone, no outer loop: q-dot follows q_c",
                            f"(7.4), {_EQUATIONS['none']}", _pitch_parameters("none"))
LateralNDIP = _lateral("LateralNDIP", "p")
LateralNDIPI = _lateral("LateralNDIPI", "pi")
LateralNDIRQ = _lateral("LateralNDIRQ", "rq")
LateralNDITracking = _lateral("LateralNDITracking", "tracking")

NDI_CONTROLLERS = [PitchRateNDIP, PitchRateNDIPI, PitchRateNDIRQ, PitchRateNDITracking, PitchRateInversion,
                   LateralNDIP, LateralNDIPI, LateralNDIRQ, LateralNDITracking]
