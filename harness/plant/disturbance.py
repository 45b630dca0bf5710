"""The true pitch disturbance of a run, beside a disturbance observer's estimate (thesis section 9.5).

d = delta_f + delta_g de (9.31) is what the plant's pitch acceleration has that the controller's design
model lacks. The native plant knows its own: q-dot is recomputed from the recorded state with the
plant's equations and the derivatives at each sample's Mach and altitude; d is that minus the design
model's q-dot (the controller's ``nominal_q_dot``).
"""

from __future__ import annotations

import numpy as np

from harness.plant.aircraft_data import default_schedule
from harness.plant.atmosphere import gravity_fps2
from harness.plant.equations import DEFAULT_EQUATIONS, Q, ReferenceArrays, state_rates
from harness.flight_points import FlightPoint, reference_condition
from harness.results import Result
from harness.state import STATE_FIELDS, State

_PLANT_STATE = ("u_pert_fps", "v_fps", "w_pert_fps", "p_rad_s", "q_rad_s", "r_rad_s", "phi_rad", "theta_rad",
                "psi_rad", "altitude_ft")


def plant_pitch_acceleration(result: Result) -> np.ndarray:
    """q-dot (rad/s^2) of the native plant at every recorded sample, the samples taken as a batch."""
    data = result.data
    meta = result.metadata
    ref = result.reference if result.reference is not None else reference_condition(
        FlightPoint(meta["point"]["mach"], meta["point"]["altitude_ft"]))
    n = len(data)
    arrays = ReferenceArrays.from_references([ref] * n)
    x = data[list(_PLANT_STATE)].to_numpy().T
    surfaces = tuple(data[f"{s}_rad"].to_numpy() for s in ("elevator", "aileron", "rudder"))
    coefficients = default_schedule().lookup(data["mach"].to_numpy(), data["altitude_ft"].to_numpy())
    equations = meta["backend"].get("equations", DEFAULT_EQUATIONS)
    rates = state_rates(x, coefficients, surfaces, arrays, gravity_fps2(data["altitude_ft"].to_numpy()), equations)[0]
    return rates[Q]


def add_true_disturbance(result: Result, controller) -> None:
    """Add the column ``disturbance_true_rad_s2`` when the controller has a design model of q-dot."""
    if not hasattr(controller, "nominal_q_dot") or result.metadata["backend"]["name"] != "native":
        return
    state = State(result.data[list(STATE_FIELDS)].to_numpy().T)
    result.data["disturbance_true_rad_s2"] = plant_pitch_acceleration(result) - controller.nominal_q_dot(state)
