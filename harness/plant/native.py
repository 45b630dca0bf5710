"""The native reference plant: the thesis's derivative model (6.21)-(6.22) with its actuators.

Fixed-step classical RK4 over the rigid-body states; the actuators are discrete (Tustin) and run
once per step before the integration, as JSBSim's flight-control system runs before its equations
of motion. The derivatives are looked up once per step at the current Mach and altitude and held
over the four RK4 stages (JSBSim too evaluates its aerodynamics once per frame); the trim reference
stays at the initial point; thrust is constant.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from harness.plant.actuators import ACTUATOR_MODELS, ActuatorBank, Surfaces, actuator_specs, max_step_s
from harness.plant.aircraft_data import ScheduleTable, default_schedule
from harness.backend import BackendBase
from harness.plant.atmosphere import calibrated_airspeed_kts, gravity_fps2, speed_of_sound_fps, temperature_pressure
from harness.plant.equations import (
    ALTITUDE, DEFAULT_EQUATIONS, EQUATION_VARIANTS, N_STATES, P, PHI, PSI, Q, R, THETA, U, V, W, ReferenceArrays,
    StepTerms, stage_rates, state_rates,
)
from harness.errors import HarnessError
from harness.flight_points import FlightPoint, reference_conditions
from harness.state import State, sample_time_s
from harness.plant.turbulence import DrydenTurbulence

DEFAULT_DT_S = 0.01
ACCELERATIONS = ("udot_fps2", "vdot_fps2", "wdot_fps2", "pdot_rad_s2", "qdot_rad_s2", "rdot_rad_s2")


def check_step(dt_s: float, specs) -> None:
    """Refuse a step that is not positive or too coarse to resolve the actuators."""
    limit = max_step_s(specs)
    if not (np.isfinite(dt_s) and 0.0 < dt_s <= limit):
        raise HarnessError(
            f"Step {dt_s:g} s is not accepted; use a step above 0 and at most {limit:.4f} s "
            "(the fastest actuator pole times the step must not exceed 1)."
        )


class NativeBackend(BackendBase):
    """N independent B747 cases in lockstep on numpy arrays (N = 1 is a single run)."""

    name = "native"
    max_batch = None  # numpy arrays: a batch is as large as memory allows (runner.check_work)

    def __init__(
        self,
        dt_s: float = DEFAULT_DT_S,
        equations: str = DEFAULT_EQUATIONS,
        rudder_variant: str = "thesis",
        schedule: ScheduleTable | None = None,
        actuators: str = "thesis",
        turbulence: DrydenTurbulence | None = None,
        derivative_scales: np.ndarray | None = None,
    ):
        if equations not in EQUATION_VARIANTS:
            raise HarnessError(f"Unknown equations '{equations}'; accepted: {', '.join(EQUATION_VARIANTS)}.")
        super().__init__()
        check_step(float(dt_s), actuator_specs(rudder_variant))
        self.dt_s = float(dt_s)
        self.equations = equations
        self.rudder_variant = rudder_variant
        self.actuator_model = actuators
        self.turbulence = turbulence
        # scale factors on the tables' quantities, shape (n_quantities, N) for a batch of N: the
        # parameter uncertainty of a Monte Carlo case (1 everywhere is the nominal aircraft)
        self.derivative_scales = derivative_scales
        if actuators not in ACTUATOR_MODELS:
            raise HarnessError(f"Unknown actuator model '{actuators}'; accepted: {', '.join(ACTUATOR_MODELS)}.")
        self.schedule = default_schedule() if schedule is None else schedule
        self._actuators: ActuatorBank | None = None

    def options(self) -> dict:
        return {"equations": self.equations, "rudder_variant": self.rudder_variant, "actuators": self.actuator_model,
                "dt_s": self.dt_s, **(self.turbulence.options() if self.turbulence else {})}

    def reset(self, points: Sequence[FlightPoint]) -> State:
        self.check_points(points)
        refs = reference_conditions(list(points), self.schedule)
        n = len(refs)

        def column(attr):
            return np.array([getattr(r, attr) for r in refs])

        self._references = refs
        self._ref = ReferenceArrays.from_references(refs)
        self._actuators = ActuatorBank(self.dt_s, n, self.rudder_variant, self.actuator_model)
        zeros = np.zeros(n)
        self._actuators.reset(Surfaces(zeros, zeros, zeros))
        self._x = np.zeros((N_STATES, n))
        self._x[THETA] = self._ref.theta0_rad
        self._x[ALTITUDE] = np.array([p.altitude_ft for p in points], dtype=float)
        self._steps = 0
        if self.turbulence is not None:
            self.turbulence.reset(self._x[ALTITUDE], column("tas_fps"), self.dt_s)
        self._gust = (zeros, zeros, zeros)
        surfaces = Surfaces(zeros, zeros, zeros)
        air = self._air_data(self._x)
        _, w_dot, nz = state_rates(
            self._x, self.schedule.lookup(air[2], self._x[ALTITUDE]), surfaces, self._ref, gravity_fps2(self._x[ALTITUDE]),
            self.equations,
        )
        self._state = self._make_state(air, surfaces, surfaces, w_dot, nz)
        return self._state

    def step(self, commands: Surfaces) -> State:
        state = self.state
        commands = Surfaces(*commands).for_cases(state.n_cases)
        surfaces = self._actuators.step(commands, state.vc_kts)
        x = self._x
        coefficients = self.schedule.lookup(state.mach, state.altitude_ft)
        if self.derivative_scales is not None:
            coefficients = coefficients * self.derivative_scales
        g = gravity_fps2(state.altitude_ft)
        dt, ref, variant = self.dt_s, self._ref, self.equations
        gust = self.turbulence.step() if self.turbulence is not None else None
        terms = StepTerms(coefficients, surfaces)
        k1, w_dot, nz = stage_rates(x, terms, ref, g, variant, gust, load_factor=True)
        k2 = stage_rates(x + 0.5 * dt * k1, terms, ref, g, variant, gust)
        k3 = stage_rates(x + 0.5 * dt * k2, terms, ref, g, variant, gust)
        k4 = stage_rates(x + dt * k3, terms, ref, g, variant, gust)
        if gust is not None:
            self._gust = gust
        self._x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self._steps += 1
        self._state = self._make_state(self._air_data(self._x), commands, surfaces, w_dot, nz)
        return self._state

    def _air_data(self, x):
        """Air-relative true airspeed (ft/s), body U, Mach, calibrated airspeed (kt), body W, and the
        air-relative body velocities (with the current gusts)."""
        big_u = self._ref.u0_fps + x[U]
        big_w = self._ref.w0_fps + x[W]
        u_air, v_air, w_air = big_u - self._gust[0], x[V] - self._gust[1], big_w - self._gust[2]
        tas = np.sqrt(u_air * u_air + v_air * v_air + w_air * w_air)
        temperature, pressure = temperature_pressure(x[ALTITUDE])
        mach = tas / speed_of_sound_fps(temperature)
        return tas, big_u, mach, calibrated_airspeed_kts(mach, pressure), big_w, (u_air, v_air, w_air)

    def _make_state(self, air, commands: Surfaces, surfaces: Surfaces, w_dot, nz) -> State:
        tas, big_u, mach, vc, big_w, (u_air, v_air, w_air) = air
        x = self._x
        n = x.shape[1]
        return State.from_fields(
            time_s=np.full(n, sample_time_s(self._steps, self.dt_s)),
            u_fps=big_u,
            v_fps=x[V],
            w_fps=big_w,
            u_pert_fps=x[U],
            w_pert_fps=x[W],
            p_rad_s=x[P],
            q_rad_s=x[Q],
            r_rad_s=x[R],
            phi_rad=x[PHI],
            theta_rad=x[THETA],
            psi_rad=x[PSI],
            theta_pert_rad=x[THETA] - self._ref.theta0_rad,
            altitude_ft=x[ALTITUDE],
            tas_fps=tas,
            mach=mach,
            vc_kts=vc,
            alpha_rad=np.arctan2(w_air, u_air),
            beta_rad=np.arctan2(v_air, np.sqrt(u_air * u_air + w_air * w_air)),
            wdot_fps2=w_dot,
            nz_g=nz,
            elevator_cmd_rad=commands.elevator_rad,
            aileron_cmd_rad=commands.aileron_rad,
            rudder_cmd_rad=commands.rudder_rad,
            elevator_rad=surfaces.elevator_rad,
            aileron_rad=surfaces.aileron_rad,
            rudder_rad=surfaces.rudder_rad,
            rudder_limit_rad=self._actuators.rudder_limit(vc),
            u_gust_fps=self._gust[0],
            v_gust_fps=self._gust[1],
            w_gust_fps=self._gust[2],
        )


def accelerations_at_trim(point: FlightPoint, equations: str = DEFAULT_EQUATIONS) -> dict[str, float]:
    """The native plant's body-axis accelerations at the reference condition of a point, surfaces at trim
    (zero by construction of the reference condition: what ``trim`` shows beside JSBSim's)."""
    backend = NativeBackend(equations=equations)
    backend.reset([point])
    x = backend._x
    zeros = Surfaces(np.zeros(1), np.zeros(1), np.zeros(1))
    rates, _, _ = state_rates(x, backend.schedule.lookup([point.mach], [point.altitude_ft]), zeros, backend._ref,
                              gravity_fps2(x[ALTITUDE]), equations)
    return {name: float(value[0]) for name, value in zip(ACCELERATIONS, rates)}
