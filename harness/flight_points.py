"""Named flight points and the reference (trim) condition at any point of the data envelope."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from harness.plant.aircraft_data import ScheduleTable, condition_coordinates, default_schedule
from harness.plant.atmosphere import calibrated_airspeed_kts, isa
from harness.errors import HarnessError
from harness.units import G0_FPS2

# Thesis Table 7.3: typical flight points of the four flight phases.
THESIS_POINTS = {
    "climb": (0.76, 25000.0),
    "cruise": (0.85, 36000.0),
    "descent": (0.5, 20000.0),
    "approach": (0.25, 8000.0),
}

# Thesis chapter 8's cruise (sections 8.2.2 and 8.2.3: "cruise point, Mach number 0.85 and Altitude
# 40000ft"), where its SMC laws are designed and first flown; not Table 7.3's cruise.
CHAPTER_8_POINTS = {"cruise-ch8": (0.85, 40000.0)}


@dataclass(frozen=True)
class FlightPoint:
    mach: float
    altitude_ft: float
    name: str = ""

    @property
    def label(self) -> str:
        """The one spelling of a point in files and tables: its name, or ``M0.6_30000ft``."""
        return self.name or f"M{self.mach:g}_{self.altitude_ft:g}ft"


def named_points() -> dict[str, FlightPoint]:
    """The thesis's four points (Table 7.3), chapter 8's cruise, then the ten CR-2144 conditions FC1..FC10."""
    points = {name: FlightPoint(m, h, name) for name, (m, h) in {**THESIS_POINTS, **CHAPTER_8_POINTS}.items()}
    for name, (mach, altitude_ft) in condition_coordinates().items():
        points[name] = FlightPoint(mach, altitude_ft, name)
    return points


def point_by_name(name: str) -> FlightPoint:
    points = named_points()
    if name not in points:
        raise HarnessError(f"Unknown flight point '{name}'; known points: {', '.join(points)}.")
    return points[name]


_LABEL = re.compile(r"M(?P<mach>[^_/]+)_(?P<altitude>[^_/]+)ft")


def parse_point(text: str) -> FlightPoint:
    """The one reading of a flight point given as text: a name (``cruise``, ``FC8``), ``MACH/ALTITUDE_FT``
    (``0.8/40000``) or a point's own label (``M0.8_40000ft``), inside the data envelope."""
    label = _LABEL.fullmatch(text)
    if label:
        mach_text, altitude_text = label["mach"], label["altitude"]
    elif "/" in text:
        mach_text, _, altitude_text = text.partition("/")
    else:
        return point_by_name(text)
    try:
        mach, altitude_ft = float(mach_text), float(altitude_text)
    except ValueError:
        raise HarnessError(f"Flight point '{text}' is neither a named point ({', '.join(named_points())}) nor "
                           "MACH/ALTITUDE_FT such as 0.8/40000 (or its label, M0.8_40000ft).") from None
    return point_at(mach, altitude_ft)


def point_at(mach: float, altitude_ft: float, schedule: ScheduleTable | None = None) -> FlightPoint:
    """A point given by Mach and altitude, refused when it lies outside the data envelope."""
    schedule = default_schedule() if schedule is None else schedule
    mach_low, mach_high = schedule.mach_range
    alt_low, alt_high = schedule.altitude_range_ft
    if not (math.isfinite(mach) and mach_low <= mach <= mach_high):
        raise HarnessError(f"Mach {mach:g} is outside the data envelope; accepted: {mach_low:g} to {mach_high:g}.")
    if not (math.isfinite(altitude_ft) and alt_low <= altitude_ft <= alt_high):
        raise HarnessError(
            f"Altitude {altitude_ft:g} ft is outside the data envelope; accepted: {alt_low:g} to {alt_high:g} ft."
        )
    return FlightPoint(float(mach), float(altitude_ft))


@dataclass(frozen=True)
class ReferenceCondition:
    """Trim at a point: ISA, V = M a, gamma = 0, theta0 = alpha0 (body axes, CR-2144 convention)."""

    point: FlightPoint
    tas_fps: float
    alpha_rad: float
    theta_rad: float
    u_fps: float  # U0 = V cos(alpha0)
    w_fps: float  # W0 = V sin(alpha0)
    mass_slug: float
    Ix_slugft2: float
    Iy_slugft2: float
    Iz_slugft2: float
    Ixz_slugft2: float
    dynamic_pressure_psf: float
    vc_kts: float


def reference_conditions(points: list[FlightPoint], schedule: ScheduleTable | None = None) -> list[ReferenceCondition]:
    """The trim at each point, computed for all points at once (one table lookup for the batch)."""
    schedule = default_schedule() if schedule is None else schedule
    mach = np.array([p.mach for p in points], dtype=float)
    altitude_ft = np.array([p.altitude_ft for p in points], dtype=float)
    data = dict(zip(schedule.quantities, schedule.lookup(mach, altitude_ft)))
    air = isa(altitude_ft)
    tas = mach * air.speed_of_sound_fps
    alpha = data["alpha_trim_rad"]
    columns = {
        "tas_fps": tas,
        "alpha_rad": alpha,
        "theta_rad": alpha,
        "u_fps": tas * np.cos(alpha),
        "w_fps": tas * np.sin(alpha),
        "mass_slug": data["weight_lb"] / G0_FPS2,
        "Ix_slugft2": data["Ix_slugft2"],
        "Iy_slugft2": data["Iy_slugft2"],
        "Iz_slugft2": data["Iz_slugft2"],
        "Ixz_slugft2": data["Ixz_slugft2"],
        "dynamic_pressure_psf": 0.5 * air.density_slug_ft3 * tas**2,
        "vc_kts": calibrated_airspeed_kts(mach, air.pressure_psf),
    }
    return [
        ReferenceCondition(point=point, **{name: float(values[i]) for name, values in columns.items()})
        for i, point in enumerate(points)
    ]


def reference_condition(point: FlightPoint, schedule: ScheduleTable | None = None) -> ReferenceCondition:
    return reference_conditions([point], schedule)[0]


def n_alpha_g_rad(z_w_1_s: float, z_wdot: float, u0_fps: float, g_fps2: float) -> float:
    """Normal load factor per angle of attack, n/alpha = -Zw U0 / ((1 - Zwdot) g): the thesis's section
    3.1.2 figure for FC8, -0.2941 x 672.5 / 32.2 = 6.14 g/rad, takes Zw from its w-dot-solved (3.6)."""
    return -z_w_1_s / (1.0 - z_wdot) * u0_fps / g_fps2
