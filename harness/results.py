"""What a run returns: one Result per case (time histories, what produced them, how the run ended, its
metrics), and how the runner builds it from the batch's record."""

from __future__ import annotations

import functools
import platform
from dataclasses import dataclass, field
from importlib import metadata
from typing import Literal, get_args

import numpy as np
import pandas as pd

from harness.flight_points import FlightPoint, ReferenceCondition
from harness.metrics import ALL_METRIC_KEYS, DEFAULT_RULES, ResponseRules, step_metrics
from harness.plant.actuators import actuator_specs
from harness.plant.aircraft_data import default_schedule
from harness.scenarios import Scenario
from harness.specs.sheet import builtin_constant
from harness.state import COMMAND_FIELDS

# how a case ended: ran its duration inside the model, ran it but left the derivative model's validity
# (MODEL_VALIDITY), left the physical bounds, got a non-finite command, its controller raised or returned the
# wrong shape, or its controller blew the wall-time limit
Status = Literal["ok", "outside-model", "diverged", "nonfinite-command", "controller-error", "timeout"]
STATUSES: tuple[Status, ...] = get_args(Status)


@dataclass
class Result:
    """One case: its time histories, what produced them, and how the run ended."""

    data: pd.DataFrame
    metadata: dict
    status: Status = "ok"
    stop: dict | None = None  # {"time_s": .., "reason": ..} when the run stopped early
    envelope: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    point: FlightPoint | None = None  # where the case flew (also in metadata, for the JSON)
    reference: ReferenceCondition | None = None  # its trim

    def summary(self) -> dict:
        return {
            "status": self.status,
            "stop": self.stop,
            "envelope": self.envelope,
            "metrics": self.metrics,
            "metadata": self.metadata,
        }


@functools.lru_cache(maxsize=1)
def package_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for package in ("b747-harness", "numpy", "scipy", "pandas"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "not installed"
    return versions


# Where the derivative model holds: the angle of attack and sideslip within this many degrees of the trim, the
# specification sheets' validity_angle_deg (common.toml, where its reason is given). A run's status records it at
# the built-in value; a sheet grades by its own (harness.specs.grade). Leaving the tables' Mach and altitude
# range is recorded (``left_at_s``, ...), not counted: the tables hold their edge value there, and chapter 8's
# cruise sits on the tables' top edge (40,000 ft), which every climbing response of the thesis's campaigns leaves.
MODEL_VALIDITY_ANGLE_DEG = builtin_constant("validity_angle_deg")
MODEL_VALIDITY = f"alpha within {MODEL_VALIDITY_ANGLE_DEG:g} deg of its trim and |beta| <= {MODEL_VALIDITY_ANGLE_DEG:g} deg"


def envelope_record(mach: np.ndarray, altitude_ft: np.ndarray, time_s: np.ndarray,
                    alpha_pert_rad: np.ndarray | None = None, beta_rad: np.ndarray | None = None) -> dict:
    """When the run first left the data envelope, for how long and how far; and, with the angles, the same of
    the derivative model's validity (MODEL_VALIDITY): ``left_model_at_s``, ``time_outside_model_s``,
    ``max_angle_outside_deg`` (how far beyond the bound)."""
    schedule = default_schedule()
    (m_lo, m_hi), (h_lo, h_hi) = schedule.mach_range, schedule.altitude_range_ft
    mach_out = np.maximum(m_lo - mach, mach - m_hi)
    alt_out = np.maximum(h_lo - altitude_ft, altitude_ft - h_hi)
    off_table = (mach_out > 0) | (alt_out > 0)
    outside = np.nonzero(off_table)[0]
    step_s = float(time_s[1] - time_s[0]) if len(time_s) > 1 else 0.0
    record = {
        "left_at_s": float(time_s[outside[0]]) if len(outside) else None,
        "time_outside_s": float(len(outside) * step_s),
        "max_mach_outside": float(max(0.0, mach_out.max())) if len(mach) else 0.0,
        "max_altitude_outside_ft": float(max(0.0, alt_out.max())) if len(mach) else 0.0,
    }
    if alpha_pert_rad is None or beta_rad is None:
        return record
    angle_out_deg = np.degrees(np.maximum(np.abs(alpha_pert_rad), np.abs(beta_rad))) - MODEL_VALIDITY_ANGLE_DEG
    invalid = np.nonzero(angle_out_deg > 0)[0]
    return {**record, "left_model_at_s": float(time_s[invalid[0]]) if len(invalid) else None,
            "time_outside_model_s": float(len(invalid) * step_s),
            "max_angle_outside_deg": float(max(0.0, angle_out_deg.max())) if len(mach) else 0.0}


def outside_model_reason(envelope: dict) -> str:
    """How a run left the derivative model's validity, in one sentence."""
    return (f"left the derivative model's validity ({MODEL_VALIDITY}) at {envelope['left_model_at_s']:.2f} s, by up "
            f"to {envelope['max_angle_outside_deg']:.3g} deg, for {envelope['time_outside_model_s']:.2f} s")


def per_case(value) -> bool:
    """Whether a controller parameter holds one value per case (harness.state.ControllerLike)."""
    return isinstance(value, (tuple, list, np.ndarray))


def case_params(params, local: int) -> dict:
    """A controller's parameters as case ``local`` of its group sees them: per-case values taken apart."""
    return {name: (value[local].item() if isinstance(value, np.ndarray) else value[local]) if per_case(value) else value
            for name, value in params.items()}


def case_result(i, local, record, recorded, commands, signals, last_row, status, stop, backend, controller,
                 scenario, point, duration_s, seed) -> Result:
    """Case i of the batch, case ``local`` of its group (whose commands and signals these are)."""
    rows = slice(0, last_row + 1)
    columns = {name: record[rows, j, i] for j, name in enumerate(recorded)}
    columns.update({name: commands[name][rows] for name in COMMAND_FIELDS})
    columns.update({name: values[rows, local] for name, values in signals.items()})
    # one float block: a DataFrame built from a dict of columns copies and checks each one
    data = pd.DataFrame(np.column_stack(list(columns.values())), columns=_column_index(tuple(columns)), copy=False)
    ref = backend.references[i]
    metadata = {
        "point": {"name": point.name, "mach": point.mach, "altitude_ft": point.altitude_ft},
        "reference": {
            "tas_fps": ref.tas_fps, "alpha_rad": ref.alpha_rad, "theta_rad": ref.theta_rad,
            "u_fps": ref.u_fps, "w_fps": ref.w_fps, "mass_slug": ref.mass_slug, "vc_kts": ref.vc_kts,
            # the aircraft flown's n/alpha where the backend knows it (the native plant, under an uncertainty too)
            **({"n_alpha_g_rad": backend.n_alpha_g_rad[i]} if getattr(backend, "n_alpha_g_rad", None) else {}),
        },
        "backend": {"name": backend.name, **backend.options()},
        "controller": {"name": controller.name, "params": case_params(controller.params, local)},
        "scenario": {"name": scenario.name, "params": dict(scenario.params)},
        "dt_s": backend.dt_s,
        "duration_s": duration_s,
        "seed": seed,
        "versions": package_versions(),
    }
    mach, altitude_ft = columns["mach"], columns["altitude_ft"]
    alpha_pert, beta = columns["alpha_rad"] - ref.alpha_rad, columns["beta_rad"]
    finite = np.isfinite(mach) & np.isfinite(altitude_ft) & np.isfinite(alpha_pert) & np.isfinite(beta)
    envelope = envelope_record(mach[finite], altitude_ft[finite], columns["time_s"][finite], alpha_pert[finite],
                               beta[finite])
    if status == "ok" and envelope["left_model_at_s"] is not None:
        # it ran its duration (no stop), but on clamped tables or angles the linear derivatives do not describe
        status, envelope["outside_model"] = "outside-model", outside_model_reason(envelope)
    return Result(data=data, metadata=metadata, status=status, stop=stop, envelope=envelope,
                  metrics=_run_metrics(status, columns, scenario, duration_s), point=point, reference=ref)


@functools.lru_cache(maxsize=64)
def _column_index(names: tuple[str, ...]) -> pd.Index:
    """One (immutable) column index for all the cases of a run, not one built per case."""
    return pd.Index(names)


def _run_metrics(status: Status, columns, scenario: Scenario, duration_s: float) -> dict:
    """A run's step metrics; none for a run that stopped early (an overshoot read off a departure is no
    overshoot)."""
    return result_metrics(columns, scenario, duration_s) if status == "ok" else dict.fromkeys(ALL_METRIC_KEYS)


def result_metrics(data, scenario: Scenario, duration_s: float, window_s: tuple[float, float] | None = None,
                   rules: ResponseRules = DEFAULT_RULES) -> dict:
    """The step metrics of the scenario's tracked response over ``window_s`` (default: the scenario's
    metric window), read by ``rules`` (a specification sheet's); all None where nothing is tracked. ``data``: a
    Result's frame, or its columns by name."""
    window = scenario.metric_window_s(duration_s) if window_s is None else window_s
    tracking = scenario.tracking
    if window is None or tracking is None or len(data["time_s"]) < 3:
        return dict.fromkeys(ALL_METRIC_KEYS)
    return step_metrics(
        np.asarray(data["time_s"]),
        np.asarray(data[tracking.signal]),
        np.asarray(data[tracking.command]),
        window,
        np.asarray(data[f"{tracking.surface}_rad"]),
        actuator_specs()[tracking.surface].rate_limit_rad_s,
        rules,
    )
