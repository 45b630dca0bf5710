"""Sweep specification (TOML): backends x controllers (with parameter grids) x flight points (named or a
Mach x altitude grid) x scenarios x turbulence x uncertainty samples, expanded lazily into cases.

    [sweep]        name, seed, duration_s, dt_s, backends, scenarios, batch_size, time_limit_s (per case)
    [[controllers]] name, params (fixed), grid (lists: every combination)
    [points]       names, mach, altitude_ft (the grid: every Mach with every altitude)
    [uncertainty]  samples, method (uniform | normal | lhs), derivatives (name = fraction, e.g. Mde = 0.2
                   for +-20 %), sensor_noise (State field = standard deviation), turbulence (none | moderate)
    [output]       histories (store time histories), levels (LOES short-period level of q-steps)

Every random draw comes from the spec's seed: sample j's scale factors from (seed, j) (uniform: in
1 +- fraction; normal: sigma = fraction / 2, clipped to +- fraction; lhs: a Latin hypercube over all
samples), and its turbulence and sensor noise from the seed (seed, j) too (common random numbers across
controllers and points). A case carries the drawn values, so it is reproducible from its key alone.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from harness.aircraft_data import TABLE_QUANTITIES, default_schedule
from harness.errors import HarnessError
from harness.flight_points import named_points
from harness.native import DEFAULT_DT_S
from harness.scenarios import SCENARIOS
from harness.state import STATE_FIELDS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

_SECTIONS = {
    "sweep": {"name", "seed", "duration_s", "dt_s", "backends", "scenarios", "batch_size", "time_limit_s"},
    "controllers": {"name", "params", "grid"},
    "points": {"names", "mach", "altitude_ft"},
    "uncertainty": {"samples", "method", "derivatives", "sensor_noise", "turbulence"},
    "output": {"histories", "levels"},
}
METHODS = ("uniform", "normal", "lhs")
BACKEND_NAMES = ("native", "jsbsim")


@dataclass(frozen=True)
class Case:
    backend: str
    controller: str
    params: tuple[tuple[str, object], ...]
    point: str
    mach: float
    altitude_ft: float
    scenario: str
    duration_s: float
    dt_s: float
    turbulence: str
    sample: int
    scales: tuple[tuple[str, float], ...]
    sensor_noise: tuple[tuple[str, float], ...]
    seed: int

    def key(self) -> str:
        text = json.dumps(asdict(self), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:24]

    def batch_key(self) -> tuple:
        """Cases with the same batch key run in one vectorised batch."""
        return (self.backend, self.controller, self.params, self.scenario, self.duration_s, self.dt_s,
                self.turbulence, tuple(name for name, _ in self.sensor_noise))


@dataclass(frozen=True)
class SweepSpec:
    name: str
    seed: int
    duration_s: float | None
    dt_s: float
    backends: tuple[str, ...]
    scenarios: tuple[str, ...]
    batch_size: int
    controllers: tuple[tuple[str, tuple[tuple[str, object], ...]], ...]  # expanded grid
    points: tuple[tuple[str, float, float], ...]
    samples: int
    method: str
    derivatives: tuple[tuple[str, float], ...]
    sensor_noise: tuple[tuple[str, float], ...]
    turbulence: tuple[str, ...]
    histories: bool
    levels: bool
    text: str
    time_limit_s: float = 300.0  # per case: a unit of N cases may take N times this

    @property
    def n_cases(self) -> int:
        return (len(self.backends) * len(self.controllers) * len(self.points) * len(self.scenarios)
                * len(self.turbulence) * self.samples)

    def scales(self, sample: int) -> tuple[tuple[str, float], ...]:
        """The derivative scale factors of one sample, from the spec's seed."""
        if not self.derivatives:
            return ()
        rng = np.random.default_rng([self.seed, sample])
        fractions = np.array([f for _, f in self.derivatives])
        if self.method == "uniform":
            unit = rng.uniform(-1.0, 1.0, len(fractions))
        elif self.method == "normal":
            unit = np.clip(rng.normal(0.0, 0.5, len(fractions)), -1.0, 1.0)
        else:
            strata = np.array([np.random.default_rng([self.seed, 10_000 + d]).permutation(self.samples)[sample]
                               for d in range(len(fractions))])
            unit = 2.0 * (strata + rng.uniform(0.0, 1.0, len(fractions))) / self.samples - 1.0
        return tuple((name, float(1.0 + u * f)) for (name, f), u in zip(self.derivatives, unit))

    def cases(self) -> Iterator[Case]:
        """Every case, lazily, batchable dimensions (points, samples) innermost."""
        for backend, (controller, params), scenario, turbulence in itertools.product(
                self.backends, self.controllers, self.scenarios, self.turbulence):
            for sample in range(self.samples):
                scales = self.scales(sample)
                for point, mach, altitude in self.points:
                    yield Case(backend, controller, params, point, mach, altitude, scenario,
                               self.duration_s if self.duration_s is not None else SCENARIOS[scenario].duration_s,
                               self.dt_s, turbulence, sample, scales, self.sensor_noise,
                               self.seed * 1_000_003 + sample)


def _refuse(message: str):
    raise HarnessError(message)


def _check_keys(table: dict, section: str, allowed: set[str]) -> None:
    for key in table:
        if key not in allowed:
            _refuse(f"Unknown key '{key}' in [{section}]; accepted: {', '.join(sorted(allowed))}.")


def _list(value, key: str, kind=str) -> list:
    values = value if isinstance(value, list) else [value]
    if not values:
        _refuse(f"'{key}' is empty: the sweep would have no case.")
    for v in values:
        if kind is float and not (isinstance(v, (int, float)) and math.isfinite(v)):
            _refuse(f"'{key}' holds {v!r}; give numbers.")
        if kind is str and not isinstance(v, str):
            _refuse(f"'{key}' holds {v!r}; give names in quotes.")
    return values


def load_spec(path: Path) -> SweepSpec:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        _refuse(f"Cannot read the sweep spec {path}: {exc.strerror}.")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        _refuse(f"The sweep spec {path} is not valid TOML: {exc}.")
    return parse_spec(data, text)


def parse_spec(data: dict, text: str = "") -> SweepSpec:
    for section in data:
        if section not in _SECTIONS:
            _refuse(f"Unknown section '[{section}]'; accepted: {', '.join(_SECTIONS)}.")
    sweep = data.get("sweep", {})
    _check_keys(sweep, "sweep", _SECTIONS["sweep"])
    backends = _list(sweep.get("backends", ["native"]), "sweep.backends")
    for b in backends:
        if b not in BACKEND_NAMES:
            _refuse(f"Unknown backend '{b}' in sweep.backends; accepted: {', '.join(BACKEND_NAMES)}.")
    scenarios = _list(sweep.get("scenarios", ["q-step"]), "sweep.scenarios")
    for s in scenarios:
        if s not in SCENARIOS:
            _refuse(f"Unknown scenario '{s}' in sweep.scenarios; accepted: {', '.join(SCENARIOS)}.")
    duration = sweep.get("duration_s")
    if duration is not None and not (isinstance(duration, (int, float)) and 0 < duration <= 3600):
        _refuse(f"sweep.duration_s = {duration!r} is not accepted; use more than 0 and at most 3600 s.")
    dt = sweep.get("dt_s", DEFAULT_DT_S)
    if not (isinstance(dt, (int, float)) and 0 < dt <= 0.0195):
        _refuse(f"sweep.dt_s = {dt!r} is not accepted; use a step above 0 and at most 0.0195 s.")
    batch_size = sweep.get("batch_size", 500)
    if not (isinstance(batch_size, int) and batch_size >= 1):
        _refuse(f"sweep.batch_size = {batch_size!r} is not accepted; use a whole number >= 1.")
    controllers = _controllers(data.get("controllers", [{"name": "none"}]))
    points = _points(data.get("points", {"names": ["cruise"]}))
    uncertainty = data.get("uncertainty", {})
    _check_keys(uncertainty, "uncertainty", _SECTIONS["uncertainty"])
    samples = uncertainty.get("samples", 1)
    if not (isinstance(samples, int) and samples >= 1):
        _refuse(f"uncertainty.samples = {samples!r} is not accepted; use a whole number >= 1.")
    method = uncertainty.get("method", "uniform")
    if method not in METHODS:
        _refuse(f"uncertainty.method = {method!r} is not accepted; use one of {', '.join(METHODS)}.")
    derivatives = uncertainty.get("derivatives", {})
    for name, fraction in derivatives.items():
        if name not in TABLE_QUANTITIES:
            _refuse(f"uncertainty.derivatives names '{name}', which is not a derivative of the data.")
        if not (isinstance(fraction, (int, float)) and 0 <= fraction < 1):
            _refuse(f"uncertainty.derivatives.{name} = {fraction!r} is not accepted; give a fraction from 0 to 1.")
    noise = uncertainty.get("sensor_noise", {})
    for name, std in noise.items():
        if name not in STATE_FIELDS:
            _refuse(f"uncertainty.sensor_noise names '{name}', which is not a State field.")
        if not (isinstance(std, (int, float)) and std >= 0):
            _refuse(f"uncertainty.sensor_noise.{name} = {std!r} is not accepted; give a standard deviation >= 0.")
    turbulence = _list(uncertainty.get("turbulence", ["none"]), "uncertainty.turbulence")
    for t in turbulence:
        if t not in ("none", "moderate"):
            _refuse(f"uncertainty.turbulence holds {t!r}; accepted: none, moderate.")
    if "jsbsim" in backends and derivatives:
        _refuse("uncertainty.derivatives applies to the native backend only; the JSBSim aircraft file holds "
                "the nominal derivatives.")
    output = data.get("output", {})
    _check_keys(output, "output", _SECTIONS["output"])
    return SweepSpec(
        name=str(sweep.get("name", "sweep")), seed=int(sweep.get("seed", 0)), duration_s=duration, dt_s=float(dt),
        backends=tuple(backends), scenarios=tuple(scenarios), batch_size=batch_size, controllers=controllers,
        points=points, samples=samples, method=method, derivatives=tuple(sorted(derivatives.items())),
        sensor_noise=tuple(sorted(noise.items())), turbulence=tuple(turbulence),
        histories=bool(output.get("histories", False)), levels=bool(output.get("levels", False)), text=text,
        time_limit_s=_time_limit(sweep.get("time_limit_s", 300.0)))


def _time_limit(value) -> float:
    if not (isinstance(value, (int, float)) and value > 0):
        _refuse(f"sweep.time_limit_s = {value!r} is not accepted; give seconds above 0.")
    return float(value)


def _controllers(entries) -> tuple:
    from controllers.loading import resolve_controller

    if not isinstance(entries, list) or not entries:
        _refuse("[[controllers]] is empty: the sweep would have no case.")
    expanded = []
    for entry in entries:
        _check_keys(entry, "controllers", _SECTIONS["controllers"])
        name = entry.get("name")
        if not isinstance(name, str):
            _refuse("Every [[controllers]] entry needs a name.")
        controller_class = resolve_controller(name)  # built-in, installed plug-in, module:Class or file.py:Class
        fixed = dict(entry.get("params", {}))
        grid = entry.get("grid", {})
        names = sorted(grid)
        for key in names:
            _list(grid[key], f"controllers.grid.{key}", kind=object)
        for combination in itertools.product(*(grid[k] if isinstance(grid[k], list) else [grid[k]] for k in names)):
            params = {**fixed, **dict(zip(names, combination))}
            controller_class(**params)  # refuse bad parameters now, with the controller's words
            expanded.append((name, tuple(sorted(params.items()))))
    return tuple(expanded)


def _points(section: dict) -> tuple:
    _check_keys(section, "points", _SECTIONS["points"])
    known = named_points()
    points = []
    for name in _list(section["names"], "points.names") if "names" in section else []:
        if name not in known:
            _refuse(f"Unknown flight point '{name}' in points.names; known: {', '.join(known)}.")
        points.append((name, known[name].mach, known[name].altitude_ft))
    if ("mach" in section) != ("altitude_ft" in section):
        _refuse("points.mach and points.altitude_ft go together: the grid is every Mach with every altitude.")
    if "mach" in section:
        schedule = default_schedule()
        (m_lo, m_hi), (h_lo, h_hi) = schedule.mach_range, schedule.altitude_range_ft
        for mach in _list(section["mach"], "points.mach", float):
            if not m_lo <= mach <= m_hi:
                _refuse(f"points.mach holds {mach:g}, outside the data envelope {m_lo:g} to {m_hi:g}.")
            for altitude in _list(section["altitude_ft"], "points.altitude_ft", float):
                if not h_lo <= altitude <= h_hi:
                    _refuse(f"points.altitude_ft holds {altitude:g}, outside the data envelope {h_lo:g} to {h_hi:g} ft.")
                points.append((f"M{mach:g}/{altitude:g}ft", float(mach), float(altitude)))
    if not points:
        _refuse("[points] gives no flight point: set names, or mach with altitude_ft.")
    return tuple(points)
