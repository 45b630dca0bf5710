"""The closed loop: scenario -> controller -> backend, for N cases in lockstep, into Results.

One loop, Gymnasium style: at each step t_k the scenario gives the command, the controller turns
state and command into surface commands, the backend steps. Every case is watched: a case whose
state leaves physical bounds or turns non-finite stops as ``diverged``, one whose controller
returns a non-finite command stops as ``nonfinite-command``; its data up to the stop is kept and
the other cases go on. Leaving the data envelope does not stop a run (the tables clamp, as
JSBSim's do): the Result records when and how far.
"""

from __future__ import annotations

import contextlib
import functools
import platform
import signal
import threading
from dataclasses import dataclass, field
from importlib import metadata
from typing import Literal, Sequence, get_args

import numpy as np
import pandas as pd

from harness import containment
from harness.plant.actuators import Surfaces, actuator_specs
from harness.plant.aircraft_data import default_schedule
from harness.backend import Backend
from harness.errors import HarnessError
from harness.flight_points import FlightPoint, ReferenceCondition
from harness.metrics import ALL_METRIC_KEYS, step_metrics
from harness.scenarios import Scenario
from harness.state import COMMAND_FIELDS, STATE_FIELDS, STATE_INDEX, ControllerLike, State, sample_time_s
from harness.units import RAD_PER_DEG

# Physical bounds beyond which a case is called diverged: |value| <= bound, or low <= value <= high.
DIVERGENCE_BOUNDS = {
    "alpha_rad": 45.0 * RAD_PER_DEG,
    "beta_rad": 45.0 * RAD_PER_DEG,
    "theta_rad": 85.0 * RAD_PER_DEG,
    "phi_rad": 180.0 * RAD_PER_DEG,
    "p_rad_s": 3.0,
    "q_rad_s": 3.0,
    "r_rad_s": 3.0,
    "tas_fps": (50.0, 2000.0),
    "altitude_ft": (-1000.0, 100000.0),
}
MAX_DURATION_S = 3600.0
# how a case ended: ran its duration, left the physical bounds, got a non-finite command, its controller
# raised or returned the wrong shape, or its controller blew the wall-time limit
Status = Literal["ok", "diverged", "nonfinite-command", "controller-error", "timeout"]
STATUSES: tuple[Status, ...] = get_args(Status)
CASE_TIME_LIMIT_S = 300.0  # wall time a case may take in assess and sweeps before a blocking controller stops
MAX_RECORD_BYTES = 4 * 2**30  # the time histories one simulate call may hold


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


def check_work(n_steps: int, n_fields: int, n_cases: int) -> None:
    """Refuse a run whose recorded time histories would not fit in memory, before any work."""
    needed = (n_steps + 1) * n_fields * n_cases * 8
    if needed > MAX_RECORD_BYTES:
        raise HarnessError(
            f"The run would record {needed / 2**30:,.1f} GiB ({n_steps + 1:,} samples x {n_fields} signals x "
            f"{n_cases:,} cases); the limit is {MAX_RECORD_BYTES / 2**30:g} GiB: use a longer step, a shorter "
            "duration or fewer cases at once (a sweep's batch_size)."
        )


def check_duration(duration_s: float) -> None:
    if not (np.isfinite(duration_s) and 0.0 < duration_s <= MAX_DURATION_S):
        raise HarnessError(
            f"Duration {duration_s:g} s is not accepted; use more than 0 and at most {MAX_DURATION_S:g} s."
        )


def _out_of_bounds(name: str, array: np.ndarray) -> np.ndarray:
    """True where a value is non-finite or beyond its physical bound."""
    bound = DIVERGENCE_BOUNDS.get(name)
    with np.errstate(invalid="ignore"):
        if bound is None:
            return ~np.isfinite(array)
        if isinstance(bound, tuple):
            return ~((array >= bound[0]) & (array <= bound[1]))
        return ~(np.abs(array) <= bound)


# Fields watched for divergence: the bounded ones and the velocities (a non-finite value anywhere
# in the state reaches these within one step).
_WATCHED = (*DIVERGENCE_BOUNDS, "u_fps", "v_fps", "w_fps")


def _divergences(state, alive: np.ndarray) -> list[tuple[int, str]]:
    """(case, reason) for every live case whose state is non-finite or out of bounds."""
    flags = {name: _out_of_bounds(name, getattr(state, name)) for name in _WATCHED}
    found: dict[int, str] = {}
    for name, flag in flags.items():
        for i in np.nonzero(flag & alive)[0]:
            value = getattr(state, name)[i]
            reason = (f"{name} is not finite" if not np.isfinite(value)
                      else f"{name} = {value:.6g} is beyond the physical bound {DIVERGENCE_BOUNDS[name]}")
            found.setdefault(int(i), reason)
    return sorted(found.items())


def simulate(
    backend: Backend,
    controller: ControllerLike,
    scenario: Scenario,
    points: Sequence[FlightPoint],
    duration_s: float | None = None,
    seed: int | None = None,
    sensor_noise: dict[str, float] | None = None,
    noise_seeds=None,
    fields: tuple[str, ...] | None = None,
    time_limit_s: float | None = None,
) -> list[Result]:
    """Run the scenario at every point (one case each, in lockstep) and return one Result per case.

    ``sensor_noise`` maps State fields to the standard deviation of white noise added to what the
    controller sees (the recorded state stays true); case i draws from a generator seeded by
    ``noise_seeds[i]`` (default: (seed, i)). ``fields`` records only those State fields (with what
    the metrics and the envelope need), to keep big batches small. ``time_limit_s`` bounds the run's
    wall time: a controller that blocks or crawls stops every live case as ``timeout``. A controller
    that raises, or returns surfaces of the wrong shape, stops them as ``controller-error``.
    """
    duration_s = scenario.duration_s if duration_s is None else float(duration_s)
    check_duration(duration_s)
    state = backend.reset(points)
    dt = backend.dt_s
    controller.reset(state, dt)
    n_cases = state.n_cases
    n_steps = int(round(duration_s / dt))
    recorded = _recorded_fields(fields, scenario)
    check_work(n_steps, len(recorded), n_cases)
    rows = np.array([STATE_INDEX[name] for name in recorded])
    record = np.full((n_steps + 1, len(recorded), n_cases), np.nan)
    commands = {name: np.zeros(n_steps + 1) for name in COMMAND_FIELDS}
    signals: dict[str, np.ndarray] = {}  # the controller's own signals, recorded after each update
    alive = np.ones(n_cases, dtype=bool)
    last_row = np.full(n_cases, n_steps)
    stops: list[dict | None] = [None] * n_cases
    statuses = ["ok"] * n_cases
    noise = _SensorNoise(sensor_noise, noise_seeds, seed, n_cases) if sensor_noise else None

    def stop(case: int, k: int, status: str, reason: str) -> None:
        alive[case] = False
        last_row[case] = k
        statuses[case] = status
        stops[case] = {"time_s": sample_time_s(k, dt), "reason": reason}

    def stop_all(k: int, status: str, reason: str) -> None:
        for case in np.nonzero(alive)[0]:
            stop(int(case), k, status, reason)

    name = controller.name or type(controller).__name__
    k = 0
    try:
        with _time_limit(time_limit_s):
            for k in range(n_steps + 1):
                for case, reason in _divergences(state, alive):
                    stop(case, k, "diverged", reason)
                record[k] = state.values[rows]
                t = sample_time_s(k, dt)
                command = scenario.command(t)
                for field_name in COMMAND_FIELDS:
                    commands[field_name][k] = getattr(command, field_name)
                if k == n_steps or not alive.any():
                    break
                try:
                    surfaces = controller.update(t, noise.seen(state) if noise else state, command)
                    for signal_name, value in controller.signals().items():
                        if signal_name not in signals:
                            signals[signal_name] = np.full((n_steps + 1, n_cases), np.nan)
                        signals[signal_name][k] = value
                except _Timeout:
                    raise
                except (Exception, SystemExit) as exc:  # a plug-in's failure stops its cases, not the harness
                    stop_all(k, "controller-error", f"controller '{name}' raised {type(exc).__name__} in update: {exc}")
                    break
                except KeyboardInterrupt as exc:
                    if not containment.CONTAINED:  # Ctrl-C at the terminal: the user's, not the controller's
                        raise
                    stop_all(k, "controller-error", f"controller '{name}' raised {type(exc).__name__} in update")
                    break
                try:
                    surfaces = Surfaces(*surfaces).for_cases(n_cases)
                except (TypeError, ValueError) as exc:
                    stop_all(k, "controller-error", f"controller '{name}' returned surfaces that are not three "
                                                    f"arrays of shape ({n_cases},) ({exc})")
                    break
                finite = (np.isfinite(surfaces.elevator_rad) & np.isfinite(surfaces.aileron_rad)
                          & np.isfinite(surfaces.rudder_rad))
                for case in np.nonzero(alive & ~finite)[0]:
                    stop(int(case), k, "nonfinite-command", f"controller '{name}' returned a non-finite surface command")
                # stopped cases are held at zero command; their numbers no longer matter
                surfaces = Surfaces(*(np.where(alive, s, 0.0) for s in surfaces))
                quiet = np.errstate(all="ignore") if not alive.all() else contextlib.nullcontext()
                with quiet:
                    state = backend.step(surfaces)
    except _Timeout:
        stop_all(k, "timeout", f"controller '{name}' did not finish within the time limit of {time_limit_s:g} s")

    return [
        _case_result(i, record, recorded, commands, signals, last_row[i], statuses[i], stops[i], backend,
                     controller, scenario, points[i], duration_s, seed)
        for i in range(n_cases)
    ]


class _Timeout(Exception):
    pass


@contextlib.contextmanager
def _time_limit(seconds: float | None):
    """Raise _Timeout in this thread after ``seconds`` of wall time (SIGALRM: main thread only; elsewhere,
    as on Dask's worker threads, no limit is applied)."""
    if seconds is None or threading.current_thread() is not threading.main_thread():
        yield
        return

    def expire(signum, frame):
        raise _Timeout()

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


class _SensorNoise:
    """White measurement noise on chosen State fields, one seeded generator per case."""

    def __init__(self, std_by_field: dict[str, float], noise_seeds, seed, n_cases: int):
        unknown = [name for name in std_by_field if name not in STATE_INDEX]
        if unknown:
            raise HarnessError(f"Sensor noise on '{unknown[0]}' is not possible; noisy fields must be State fields.")
        self.rows = np.array([STATE_INDEX[name] for name in std_by_field])
        self.std = np.array(list(std_by_field.values()), dtype=float)[:, None]
        seeds = noise_seeds if noise_seeds is not None else [[seed or 0, i] for i in range(n_cases)]
        self.generators = [np.random.default_rng(s) for s in seeds]

    def seen(self, state: State) -> State:
        values = state.values.copy()
        draws = np.column_stack([g.standard_normal(len(self.rows)) for g in self.generators])
        values[self.rows] += self.std * draws
        return State(values)


def _envelope(mach: np.ndarray, altitude_ft: np.ndarray, time_s: np.ndarray) -> dict:
    schedule = default_schedule()
    (m_lo, m_hi), (h_lo, h_hi) = schedule.mach_range, schedule.altitude_range_ft
    mach_out = np.maximum(m_lo - mach, mach - m_hi)
    alt_out = np.maximum(h_lo - altitude_ft, altitude_ft - h_hi)
    outside = np.nonzero((mach_out > 0) | (alt_out > 0))[0]
    return {
        "left_at_s": float(time_s[outside[0]]) if len(outside) else None,
        "time_outside_s": float(len(outside) * (time_s[1] - time_s[0])) if len(outside) and len(time_s) > 1 else 0.0,
        "max_mach_outside": float(max(0.0, mach_out.max())) if len(mach) else 0.0,
        "max_altitude_outside_ft": float(max(0.0, alt_out.max())) if len(mach) else 0.0,
    }


def _recorded_fields(fields, scenario: Scenario) -> tuple[str, ...]:
    if fields is None:
        return STATE_FIELDS
    needed = {"time_s", "mach", "altitude_ft"}
    if scenario.tracking is not None:
        needed |= {scenario.tracking.signal, f"{scenario.tracking.surface}_rad"}
    return tuple(name for name in STATE_FIELDS if name in needed or name in fields)


def _case_result(i, record, recorded, commands, signals, last_row, status, stop, backend, controller, scenario,
                 point, duration_s, seed) -> Result:
    rows = slice(0, last_row + 1)
    columns = {name: record[rows, j, i] for j, name in enumerate(recorded)}
    columns.update({name: commands[name][rows] for name in COMMAND_FIELDS})
    columns.update({name: values[rows, i] for name, values in signals.items()})
    data = pd.DataFrame(columns)
    ref = backend.references[i]
    metadata = {
        "point": {"name": point.name, "mach": point.mach, "altitude_ft": point.altitude_ft},
        "reference": {
            "tas_fps": ref.tas_fps, "alpha_rad": ref.alpha_rad, "theta_rad": ref.theta_rad,
            "u_fps": ref.u_fps, "w_fps": ref.w_fps, "mass_slug": ref.mass_slug, "vc_kts": ref.vc_kts,
        },
        "backend": {"name": backend.name, **backend.options()},
        "controller": {"name": controller.name, "params": dict(controller.params)},
        "scenario": {"name": scenario.name, "params": dict(scenario.params)},
        "dt_s": backend.dt_s,
        "duration_s": duration_s,
        "seed": seed,
        "versions": package_versions(),
    }
    mach, altitude_ft = data["mach"].to_numpy(), data["altitude_ft"].to_numpy()
    finite = np.isfinite(mach) & np.isfinite(altitude_ft)
    envelope = _envelope(mach[finite], altitude_ft[finite], data["time_s"].to_numpy()[finite])
    return Result(data=data, metadata=metadata, status=status, stop=stop, envelope=envelope,
                  metrics=result_metrics(data, scenario, duration_s), point=point, reference=ref)


def result_metrics(data: pd.DataFrame, scenario: Scenario, duration_s: float,
                   window_s: tuple[float, float] | None = None) -> dict:
    """The step metrics of the scenario's tracked response over ``window_s`` (default: the scenario's
    metric window); all None where nothing is tracked."""
    window = scenario.metric_window_s(duration_s) if window_s is None else window_s
    tracking = scenario.tracking
    if window is None or tracking is None or len(data) < 3:
        return dict.fromkeys(ALL_METRIC_KEYS)
    return step_metrics(
        data["time_s"].to_numpy(),
        data[tracking.signal].to_numpy(),
        data[tracking.command].to_numpy(),
        window,
        data[f"{tracking.surface}_rad"].to_numpy(),
        actuator_specs()[tracking.surface].rate_limit_rad_s,
    )
