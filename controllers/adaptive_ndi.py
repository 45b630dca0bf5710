"""Adaptive pitch-rate NDI (thesis section 9.4): the Mach number as the one unknown parameter.

Each pitch derivative is taken linear in Mach, M_x = c1_x a + c0_x (9.23), so q-dot is linear in a:
q-dot = f1(x) a + R1(x) + (g1 a + beta) de + I(p, r) (9.24). The law (9.22) inverts that model at the
estimate a_hat; the desired dynamics are v = q_c' + alpha (q_c - q) (9.26), and the estimate follows
the gradient law a_hat' = -gamma e w, e = q - q_c, regressor w = -f1(x) - g1 de (9.28)-(9.29).

Two fits: ``thesis``, the printed (9.23) for altitudes above 35,000 ft and Mach 0.6-0.8 (it is the
straight line through FC8 and FC9), and ``ours``, a least-squares fit of our schedule over the same
region (Mach 0.6-0.8, 35,000-40,000 ft). The estimate is kept within Mach 0.5-0.9 (projection), so
that the estimated control effectiveness never crosses zero.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from controllers.base import Controller, Parameter
from controllers.design_model import design_model
from controllers.ndi import DESIGN_POINT
from harness.state import Surfaces
from harness.plant.aircraft_data import default_schedule
from harness.errors import HarnessError
from harness.state import Command, State

PITCH_DERIVATIVES = ("Mu", "Mwdot", "Mw", "Mq", "Mde")
# thesis (9.23): (slope per unit Mach, intercept)
THESIS_FIT = {
    "Mu": (-0.00066, 0.000721),
    "Mwdot": (-0.000255, 0.000088),
    "Mw": (-0.0004, -0.00073),
    "Mq": (-0.55, 0.101),
    "Mde": (-1.9, 0.36),
}
FIT_REGION = {"mach": (0.6, 0.8), "altitude_ft": (35000.0, 40000.0)}
ESTIMATE_RANGE = (0.5, 0.9)


@lru_cache(maxsize=1)
def our_fit() -> dict[str, tuple[float, float]]:
    """Least squares of each derivative on Mach over FIT_REGION (a 21 x 11 grid of the schedule)."""
    mach = np.linspace(*FIT_REGION["mach"], 21)
    altitude = np.linspace(*FIT_REGION["altitude_ft"], 11)
    grid_mach, grid_altitude = (g.ravel() for g in np.meshgrid(mach, altitude))
    schedule = default_schedule()
    values = schedule.lookup(grid_mach, grid_altitude)
    fit = {}
    for name in PITCH_DERIVATIVES:
        slope, intercept = np.polyfit(grid_mach, values[schedule.index(name)], 1)
        fit[name] = (float(slope), float(intercept))
    return fit


FITS = {"thesis": lambda: THESIS_FIT, "ours": our_fit}


class AdaptiveNDI(Controller):
    name = "adaptive-ndi"
    description = "pitch-rate NDI with the Mach number estimated by a gradient law"
    equations = "(9.22)-(9.30)"
    parameters = {
        "design_point": DESIGN_POINT,
        "fit": Parameter("thesis", "derivatives linear in Mach: thesis (9.23) or ours (same region)", per_case=False),
        "gamma": Parameter(100.0, "update gain of the gradient law (9.29); thesis 1, 10, 50, 100", positive=True),
        "alpha": Parameter(3.0, "desired dynamics gain alpha, 1/s (9.26), (9.30)", positive=True),
        "initial_mach": Parameter("design", "initial Mach estimate: 'design' (the design point's) or a number"),
    }

    def __init__(self, **params):
        super().__init__(**params)
        if self.params["fit"] not in FITS:
            raise HarnessError(f"Unknown fit '{self.params['fit']}' of controller '{self.name}'; accepted: "
                               f"{', '.join(FITS)}.")
        self.model = design_model(self.params["design_point"])
        self.fit = FITS[self.params["fit"]]()
        texts, n = self.params["initial_mach"], self.n_values or 1
        machs = np.broadcast_to(self.model.mach, (n,))
        texts = texts if isinstance(texts, tuple) else (texts,) * n
        initial = [self._initial_mach(text, mach) for text, mach in zip(texts, machs)]
        self.initial_mach = np.array(initial) if self.n_values else initial[0]

    def _initial_mach(self, text: str, design_mach: float) -> float:
        try:
            mach = float(design_mach) if text == "design" else float(text)
        except ValueError:
            raise HarnessError(f"Parameter initial_mach={text!r} of controller '{self.name}' is neither "
                               "'design' nor a number.") from None
        low, high = ESTIMATE_RANGE
        if not low <= mach <= high:
            raise HarnessError(f"Parameter initial_mach={mach:g} of controller '{self.name}' is "
                               f"outside the estimate's range {low:g} to {high:g}.")
        return mach

    def reset(self, state: State, dt_s: float) -> None:
        self.dt_s = dt_s
        self.mach_estimate = np.broadcast_to(self.initial_mach, state.n_cases).astype(float)

    def _terms(self, state: State, which: int) -> np.ndarray:
        """sum over u, w-dot, w, q of the fit's slope (0) or intercept (1) times the state."""
        f = self.fit
        return (f["Mu"][which] * state.u_pert_fps + f["Mwdot"][which] * state.wdot_fps2
                + f["Mw"][which] * state.w_pert_fps + f["Mq"][which] * state.q_rad_s)

    def update(self, t_s: float, state: State, command: Command) -> Surfaces:
        q, q_cmd = state.q_rad_s, command.q_cmd_rad_s
        p, r = state.p_rad_s, state.r_rad_s
        coupling = self.model.q_pr * p * r + self.model.q_rr_pp * (r * r - p * p)  # I(p, r) of (9.24)
        f1, r1 = self._terms(state, 0), self._terms(state, 1)
        g1, beta = self.fit["Mde"]
        a = self.mach_estimate
        v = self.params["alpha"] * (q_cmd - q)  # (9.26); q_c' of a step is zero
        elevator = (v - (f1 * a + r1 + coupling)) / (g1 * a + beta)  # (9.22)
        regressor = -f1 - g1 * state.elevator_rad  # w of (9.28), with the elevator acting now
        e = q - q_cmd
        self.mach_estimate = np.clip(a - self.dt_s * self.params["gamma"] * e * regressor, *ESTIMATE_RANGE)  # (9.29)
        zeros = np.zeros(state.n_cases)
        return Surfaces(elevator, zeros, zeros)

    def signals(self) -> dict[str, np.ndarray]:
        return {"mach_estimate": self.mach_estimate.copy()}
