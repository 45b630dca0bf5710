"""What a backend reports after every step, and what a scenario commands: arrays of N cases."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


def sample_time_s(k: int, dt_s: float) -> float:
    """Time of sample k, rounded to the nanosecond so that 190 * 0.01 is 1.9."""
    return round(k * dt_s, 9)


@dataclass(frozen=True)
class State:
    """The aircraft state of N cases, each field an array of shape (N,), units in the names.

    Velocities are body-axis components; ``*_pert_*`` are perturbations from the run's reference
    (trim) condition, the u, w and theta of the thesis's equations. Surface fields are
    perturbations from the trim deflection. ``wdot_fps2`` and ``nz_g`` come from the start of the
    step that led to this state (as JSBSim's ``accelerations/wdot-ft_sec2``).
    """

    time_s: np.ndarray
    u_fps: np.ndarray
    v_fps: np.ndarray
    w_fps: np.ndarray
    u_pert_fps: np.ndarray
    w_pert_fps: np.ndarray
    p_rad_s: np.ndarray
    q_rad_s: np.ndarray
    r_rad_s: np.ndarray
    phi_rad: np.ndarray
    theta_rad: np.ndarray
    psi_rad: np.ndarray
    theta_pert_rad: np.ndarray
    altitude_ft: np.ndarray
    tas_fps: np.ndarray
    mach: np.ndarray
    vc_kts: np.ndarray
    alpha_rad: np.ndarray
    beta_rad: np.ndarray
    wdot_fps2: np.ndarray
    nz_g: np.ndarray
    elevator_cmd_rad: np.ndarray
    aileron_cmd_rad: np.ndarray
    rudder_cmd_rad: np.ndarray
    elevator_rad: np.ndarray
    aileron_rad: np.ndarray
    rudder_rad: np.ndarray
    rudder_limit_rad: np.ndarray

    @property
    def n_cases(self) -> int:
        return len(self.time_s)

    def case(self, i: int) -> "State":
        """Case i alone, as a State with N = 1."""
        return State(**{name: getattr(self, name)[i : i + 1] for name in STATE_FIELDS})


STATE_FIELDS = tuple(f.name for f in fields(State))


@dataclass(frozen=True)
class Command:
    """What a scenario asks for at one instant (the same for every case of a batch).

    Rate commands are what a closed-loop controller tracks; the surface inputs are the open-loop
    deflections (perturbations from trim) that the ``none`` controller passes straight through.
    """

    q_cmd_rad_s: float = 0.0
    p_cmd_rad_s: float = 0.0
    r_cmd_rad_s: float = 0.0
    elevator_input_rad: float = 0.0
    aileron_input_rad: float = 0.0
    rudder_input_rad: float = 0.0


COMMAND_FIELDS = tuple(f.name for f in fields(Command))
