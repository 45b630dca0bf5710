"""Numerical linearisation of the native plant at a flight point, its modes, python-control export.

The Jacobians of the equations of motion (harness.plant.equations) are taken by central differences
at the trim of the point, with the derivatives held at that point: the result is the thesis's
linear model, e.g. (3.6) at FC8. Longitudinal states [u w q theta] (ft/s, ft/s, rad/s, rad) with
input elevator (rad); lateral states [v p r phi psi] (ft/s, rad/s, rad/s, rad, rad) with inputs
aileron and rudder (rad). Actuators are not included.
"""

from __future__ import annotations

import glob
from dataclasses import dataclass
from pathlib import Path

from typing import TYPE_CHECKING

import numpy as np

from harness.plant.aircraft_data import ScheduleTable, default_schedule
from harness.plant.atmosphere import gravity_fps2
from harness.plant.equations import (
    ALTITUDE, DEFAULT_EQUATIONS, N_STATES, P, PHI, PSI, Q, R, THETA, U, V, W, ReferenceArrays, state_rates,
)
from harness.flight_points import FlightPoint, reference_condition
from harness.outputs import output_set, whole

if TYPE_CHECKING:
    import control

LONGITUDINAL_STATES = ("u_fps", "w_fps", "q_rad_s", "theta_rad")
LATERAL_STATES = ("v_fps", "p_rad_s", "r_rad_s", "phi_rad", "psi_rad")
_LONGITUDINAL_ROWS = [U, W, Q, THETA]
_LATERAL_ROWS = [V, P, R, PHI, PSI]
_STATE_STEP = np.array([1e-3, 1e-3, 1e-3, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-2])
_INPUT_STEP_RAD = 1e-5


@dataclass(frozen=True)
class LinearModel:
    a: np.ndarray
    b: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]

    def to_control(self) -> control.StateSpace:
        """The model as a python-control state-space object (outputs = all states)."""
        n = len(self.states)
        import control  # imported when asked for: python-control is slow to import

        return control.ss(self.a, self.b, np.eye(n), np.zeros((n, len(self.inputs))),
                          states=list(self.states), inputs=list(self.inputs), outputs=list(self.states))

    @property
    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.a)


def _jacobians(point: FlightPoint, equations: str, schedule: ScheduleTable) -> tuple[np.ndarray, np.ndarray]:
    ref = reference_condition(point, schedule)
    arrays = ReferenceArrays.from_references([ref])
    coefficients = schedule.lookup(point.mach, point.altitude_ft)
    g = gravity_fps2(np.array([point.altitude_ft]))
    trim = np.zeros((N_STATES, 1))
    trim[THETA] = ref.theta_rad
    trim[ALTITUDE] = point.altitude_ft

    def rates(x, u):
        return state_rates(x, coefficients, tuple(np.array([v]) for v in u), arrays, g, equations)[0][:, 0]

    a = np.zeros((N_STATES, N_STATES))
    for j in range(N_STATES):
        dx = np.zeros((N_STATES, 1))
        dx[j] = _STATE_STEP[j]
        a[:, j] = (rates(trim + dx, (0, 0, 0)) - rates(trim - dx, (0, 0, 0))) / (2 * _STATE_STEP[j])
    b = np.zeros((N_STATES, 3))
    for j in range(3):
        du = np.zeros(3)
        du[j] = _INPUT_STEP_RAD
        b[:, j] = (rates(trim, du) - rates(trim, -du)) / (2 * _INPUT_STEP_RAD)
    return a, b


def linearise(point: FlightPoint, equations: str = DEFAULT_EQUATIONS,
              schedule: ScheduleTable | None = None) -> tuple[LinearModel, LinearModel]:
    """Longitudinal and lateral linear models of the plant at the point's trim."""
    schedule = default_schedule() if schedule is None else schedule
    a, b = _jacobians(point, equations, schedule)
    return models_from_jacobians(a, b)


def models_from_jacobians(a: np.ndarray, b: np.ndarray) -> tuple[LinearModel, LinearModel]:
    """The longitudinal and lateral models out of the Jacobians of the rates: rows and columns of ``a`` in
    the state order of harness.plant.equations (altitude, if there, is left out), columns of ``b`` elevator,
    aileron, rudder."""
    lon, lat = _LONGITUDINAL_ROWS, _LATERAL_ROWS
    longitudinal = LinearModel(a[np.ix_(lon, lon)], b[np.ix_(lon, [0])], LONGITUDINAL_STATES, ("elevator_rad",))
    lateral = LinearModel(a[np.ix_(lat, lat)], b[np.ix_(lat, [1, 2])], LATERAL_STATES,
                          ("aileron_rad", "rudder_rad"))
    return longitudinal, lateral


def _second_order(pair: np.ndarray) -> dict[str, float]:
    """Damping ratio and natural frequency of a pair of roots (complex, or two real roots)."""
    omega = float(np.sqrt(np.real(pair[0] * pair[1])))
    return {"zeta": float(-np.real(pair[0] + pair[1]) / (2.0 * omega)), "omega_rad_s": omega}


def longitudinal_modes(model: LinearModel) -> dict[str, dict[str, float]]:
    """Short period (the faster pair of roots) and phugoid (the slower pair)."""
    roots = sorted(model.eigenvalues, key=abs)
    return {"short_period": _second_order(np.array(roots[2:])), "phugoid": _second_order(np.array(roots[:2]))}


def lateral_modes(model: LinearModel) -> dict[str, dict[str, float]]:
    """Dutch roll (the oscillatory pair), roll (the fastest real root) and spiral.

    The heading root is set aside first: the real root whose eigenvector is most nearly pure psi
    (zero in both variants: nothing depends on psi but the thesis's g psi sin(theta0) side force,
    which moves the spiral and the Dutch roll instead). The spiral is the remaining real root.
    """
    values, vectors = np.linalg.eig(model.a)
    complex_idx = [i for i in range(len(values)) if abs(values[i].imag) > 1e-9]
    real_idx = [i for i in range(len(values)) if i not in complex_idx]
    psi_row = model.states.index("psi_rad")
    heading = max(real_idx, key=lambda i: abs(vectors[psi_row, i]) / np.linalg.norm(vectors[:, i]))
    remaining = sorted((i for i in real_idx if i != heading), key=lambda i: abs(values[i]))
    modes: dict[str, dict[str, float]] = {}
    if len(complex_idx) == 2:
        modes["dutch_roll"] = _second_order(values[complex_idx])
    modes["roll"] = {"eigenvalue_1_s": float(values[remaining[-1]].real)}
    modes["spiral"] = {"eigenvalue_1_s": float(values[remaining[0]].real)}
    modes["heading"] = {"eigenvalue_1_s": float(values[heading].real)}
    return modes


def export_models(models: dict[str, LinearModel], out: Path, fmt: str) -> list[Path]:
    """Write each model's A, B, C, D (C the identity: every state an output; D zero) for MATLAB or
    python-control users: ``csv``, one file per matrix with the state and input names as headers
    (``longitudinal_A.csv`` ...), or ``mat``, one ``linear_models.mat`` holding ``longitudinal_A`` ... and the
    names. Returns the files written."""
    matrices = {}
    for name, model in models.items():
        n, m = len(model.states), len(model.inputs)
        matrices[name] = {"A": (model.a, model.states), "B": (model.b, model.inputs),
                          "C": (np.eye(n), model.states), "D": (np.zeros((n, m)), model.inputs)}
    # one set: a csv export replaces an earlier mat one and the other way round
    with output_set(out, ("linear_models.mat", *(f"{glob.escape(name)}_[ABCD].csv" for name in models))):
        return _write_matrices(models, matrices, out, fmt)


def _write_matrices(models: dict[str, LinearModel], matrices: dict, out: Path, fmt: str) -> list[Path]:
    import scipy.io

    written = []
    if fmt == "mat":
        content = {f"{name}_{key}": value for name, parts in matrices.items() for key, (value, _) in parts.items()}
        content.update({f"{name}_states": list(models[name].states) for name in models})
        content.update({f"{name}_inputs": list(models[name].inputs) for name in models})
        path = out / "linear_models.mat"
        with whole(path) as temporary:
            scipy.io.savemat(temporary, content)
        return [path]
    for name, parts in matrices.items():
        for key, (value, columns) in parts.items():
            path = out / f"{name}_{key}.csv"
            rows = [",".join(["row", *columns])]
            rows += [",".join([label, *(repr(float(x)) for x in row)]) for label, row in zip(models[name].states, value)]
            with whole(path) as temporary:
                temporary.write_text("\n".join(rows) + "\n")
            written.append(path)
    return written
