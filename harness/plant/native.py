"""The native reference plant: the thesis's continuous model (6.21)-(6.22) with its actuators, compiled.

Every case is 22 states, the airframe's and its actuators', integrated together by classical RK4 at a fixed
step with the derivatives looked up at each stage's Mach and altitude and the actuators' limits applied
inside the derivative function (harness.plant.kernels, compiled per case: a case's numbers do not depend
on its batch). What the controller commands and the Dryden gusts are held over a step; the trim reference
stays at the initial point; thrust is constant.
"""

from __future__ import annotations

import functools
from typing import Sequence

import numpy as np

from harness.backend_interface import BackendBase
from harness.errors import HarnessError
from harness.flight_points import FlightPoint, reference_conditions
from harness.plant.actuators import (
    ACTUATOR_MODELS, FOLLOWER_GAIN_RAD_S, Surfaces, actuator_arrays, actuator_specs, max_step_s,
)
from harness.plant.aircraft_data import DERIVATIVES, ScheduleTable, default_schedule, read_rudder_limit_schedule
from harness.plant.atmosphere import gravity_fps2
from harness.plant.equations import (
    ALTITUDE, DEFAULT_EQUATIONS, N_STATES, THETA, ReferenceArrays, check_variant, state_rates,
)
from harness.plant.turbulence import DrydenTurbulence
from harness.plant.uncertainty import case_n_alpha_g_rad, case_parameters
from harness.state import STATE_FIELDS, State, sample_time_s

DEFAULT_DT_S = 0.01
MAX_SUBSTEPS = 64
ACCELERATIONS = ("udot_fps2", "vdot_fps2", "wdot_fps2", "pdot_rad_s2", "qdot_rad_s2", "rdot_rad_s2")


def check_step(dt_s: float, specs) -> None:
    """Refuse a step that is not positive or too coarse to resolve the actuators."""
    limit = max_step_s(specs)
    if not (np.isfinite(dt_s) and 0.0 < dt_s <= limit):
        raise HarnessError(
            f"Step {dt_s:g} s is not accepted; use a step above 0 and at most {limit:.4f} s "
            "(the fastest actuator pole times the step must not exceed 1)."
        )


def plant_model(schedule: ScheduleTable, rudder_variant: str, actuators: str, equations: str) -> tuple:
    """What the compiled plant holds fixed over a run (harness.plant.kernels.plant_rates): the derivative table
    in DERIVATIVES order and its breakpoints, the actuators, the rudder limit schedule and its smallest limit,
    the variants."""
    missing = [name for name in DERIVATIVES if name not in schedule.quantities]
    if missing:
        raise HarnessError(f"The schedule has no '{missing[0]}'; the native plant needs every derivative of "
                           "harness.plant.aircraft_data.DERIVATIVES.")
    table = np.ascontiguousarray(schedule.values[:, :, [schedule.index(name) for name in DERIVATIVES]], dtype=float)
    return (table, np.asarray(schedule.mach, dtype=float), np.asarray(schedule.altitude_ft, dtype=float),
            *_actuator_model(rudder_variant), FOLLOWER_GAIN_RAD_S, equations == "full", actuators == "ideal")


@functools.lru_cache(maxsize=None)
def _actuator_model(rudder_variant: str) -> tuple:
    """The actuators' part of plant_model, from the packaged data (read once per process and variant, as
    actuator_specs and default_schedule are; the kernels only read these arrays): the state-space matrices, the
    rate and fixed position limits, the rudder limit schedule and its smallest limit."""
    rudder_vc_kts, rudder_limit_rad = read_rudder_limit_schedule()
    return (*actuator_arrays(rudder_variant), np.asarray(rudder_vc_kts, dtype=float),
            np.asarray(rudder_limit_rad, dtype=float), float(np.min(rudder_limit_rad)))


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
        substeps: int = 1,
    ):
        check_variant(equations)
        super().__init__()
        check_step(float(dt_s), actuator_specs(rudder_variant))
        self.dt_s = float(dt_s)
        if not (isinstance(substeps, (int, np.integer)) and 1 <= substeps <= MAX_SUBSTEPS):
            raise HarnessError(f"Substeps {substeps!r} is not accepted; use a whole number from 1 to {MAX_SUBSTEPS}.")
        # RK4 steps per sample: the plant integrated finer than the controller samples it
        self.substeps = int(substeps)
        self.equations = equations
        self.rudder_variant = rudder_variant
        self.actuator_model = actuators
        self.turbulence = turbulence
        # scale factors on the tables' quantities, shape (n_quantities, N) for a batch of N: the parameter
        # uncertainty of a Monte Carlo case (1 everywhere is the nominal aircraft); what each does to the plant,
        # the mass and inertias included: harness.plant.uncertainty
        self.derivative_scales = derivative_scales
        if actuators not in ACTUATOR_MODELS:
            raise HarnessError(f"Unknown actuator model '{actuators}'; accepted: {', '.join(ACTUATOR_MODELS)}.")
        self.schedule = default_schedule() if schedule is None else schedule

    def options(self) -> dict:
        return {"equations": self.equations, "rudder_variant": self.rudder_variant, "actuators": self.actuator_model,
                "dt_s": self.dt_s, **({"substeps": self.substeps} if self.substeps > 1 else {}),
                **(self.turbulence.options() if self.turbulence else {})}

    def reset(self, points: Sequence[FlightPoint]) -> State:
        from harness.plant import kernels  # compiled (or read from the cache) on the first reset

        self.check_points(points)
        # each case's trim and derivative factors under its uncertainty scales (nominal where there are none)
        case = case_parameters(self.schedule, reference_conditions(list(points), self.schedule), self.derivative_scales)
        refs = case.references
        self.n_alpha_g_rad = case_n_alpha_g_rad(self.schedule, case)  # each case's, for its CAP (harness.specs)
        n = len(refs)
        self._kernels = kernels
        self._references = refs
        reference = ReferenceArrays.from_references(refs)
        self._refs = reference.packed()
        self._model = plant_model(self.schedule, self.rudder_variant, self.actuator_model, self.equations)
        # (N, kernels.N_SCALES): the derivative factors in DERIVATIVES order, then the lateral mix (MIX_LL ...)
        self._scales = np.ascontiguousarray(np.hstack([case.derivative_factors, case.lateral_mix]))
        self._x = np.zeros((n, kernels.N_PLANT_STATES))  # the actuators at rest at zero command
        self._x[:, THETA] = reference.theta0_rad
        self._x[:, ALTITUDE] = np.array([p.altitude_ft for p in points], dtype=float)
        self._steps = 0
        if self.turbulence is not None:
            self.turbulence.reset(self._x[:, ALTITUDE], np.array([r.tas_fps for r in refs]), self.dt_s)
        self._gusts = np.zeros((3, n))
        self._commands = np.zeros((3, n))  # what step() was asked, refilled each step (the State keeps a copy)
        values = np.empty((len(STATE_FIELDS), n))
        self._rates = np.empty_like(self._x)  # each case's rates at its state (kernels.step_batch)
        # the airframe's rates kept from the last step hold while the gusts do and the surfaces are actuator states
        self._reuse_rates = self.turbulence is None and self.actuator_model != "ideal"
        kernels.evaluate_batch(self._x, np.zeros((3, n)), self._gusts, self._refs, self._scales, self._model, 0.0, values,
                               self._rates)
        self._state = State(values)
        return self._state

    def step(self, commands: Surfaces) -> State:
        n = self._x.shape[0]
        demanded = self._commands
        try:  # each surface a value for every case, or one value for all
            demanded[0], demanded[1], demanded[2] = commands
        except ValueError:
            shapes = ", ".join(str(np.shape(c)) for c in commands)
            raise ValueError(f"surface commands of shapes {shapes} for {n} cases") from None
        if self.turbulence is not None:
            self._gusts = np.array(self.turbulence.step())
        self._steps += 1
        values = np.empty((len(STATE_FIELDS), n))
        self._kernels.step_batch(self._x, self.dt_s, self.substeps, demanded, self._gusts, self._refs, self._scales,
                                 self._model, self._reuse_rates, self._rates, sample_time_s(self._steps, self.dt_s), values)
        self._state = State(values)
        return self._state

    @property
    def plant_state(self) -> np.ndarray:
        """The plant's own states, (N, 22): the airframe's ten (harness.plant.equations) then each surface's
        actuator states (harness.plant.kernels). Read-only."""
        view = self._x.view()
        view.flags.writeable = False
        return view


def load_kernels() -> None:
    """Compile the plant's kernels, or read them from the cache, in this process: a process about to fork
    children that fly the native plant does this once, so that each child has them (a child reading the
    cache itself costs about 1.5 s)."""
    from harness.flight_points import point_by_name

    backend = NativeBackend()
    backend.reset([point_by_name("cruise")])
    backend.step(Surfaces(np.zeros(1), np.zeros(1), np.zeros(1)))


def accelerations_at_trim(point: FlightPoint, equations: str = DEFAULT_EQUATIONS) -> dict[str, float]:
    """The native plant's body-axis accelerations at the reference condition of a point, surfaces at trim
    (zero by construction of the reference condition: what ``trim`` shows beside JSBSim's)."""
    backend = NativeBackend(equations=equations)
    backend.reset([point])
    x = np.ascontiguousarray(backend.plant_state[:, :N_STATES].T)
    zeros = Surfaces(np.zeros(1), np.zeros(1), np.zeros(1))
    rates, _, _ = state_rates(x, backend.schedule.lookup([point.mach], [point.altitude_ft]), zeros,
                              ReferenceArrays.from_references(backend.references), gravity_fps2(x[ALTITUDE]), equations)
    return {name: float(value[0]) for name, value in zip(ACCELERATIONS, rates)}
