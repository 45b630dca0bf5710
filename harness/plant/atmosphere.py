"""US Standard Atmosphere 1976 (the model JSBSim uses), gravity and calibrated airspeed.

All functions take and return numpy arrays (or floats) in US units: altitude in ft above
mean sea level (geometric), pressure in lbf/ft^2, density in slug/ft^3, speeds in ft/s or kt.
The seven layers of the standard are implemented, so the model is valid from sea level to
84,852 m geopotential (about 278,000 ft geometric).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from harness.units import (
    EARTH_RADIUS_M,
    FPS_PER_KT,
    FT_PER_M,
    G0_FPS2,
    G0_M_S2,
    KG_M3_PER_SLUG_FT3,
    PA_PER_PSF,
)

GAS_CONSTANT_J_KG_K = 8314.32 / 28.9644  # R* / M0 of the 1976 standard
GAMMA_AIR = 1.4

# Layer bases: geopotential altitude (m), lapse rate (K/m); base temperature and pressure follow.
_LAYER_BASE_M = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0])
_LAPSE_K_M = np.array([-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3])
TOP_GEOPOTENTIAL_M = 84852.0
SEA_LEVEL_TEMPERATURE_K = 288.15
SEA_LEVEL_PRESSURE_PA = 101325.0


def _layer_bases() -> tuple[np.ndarray, np.ndarray]:
    temperature = [SEA_LEVEL_TEMPERATURE_K]
    pressure = [SEA_LEVEL_PRESSURE_PA]
    for i in range(len(_LAYER_BASE_M) - 1):
        dh = _LAYER_BASE_M[i + 1] - _LAYER_BASE_M[i]
        t0, p0, lapse = temperature[-1], pressure[-1], _LAPSE_K_M[i]
        t1 = t0 + lapse * dh
        if lapse == 0.0:
            p1 = p0 * np.exp(-G0_M_S2 * dh / (GAS_CONSTANT_J_KG_K * t0))
        else:
            p1 = p0 * (t1 / t0) ** (-G0_M_S2 / (GAS_CONSTANT_J_KG_K * lapse))
        temperature.append(t1)
        pressure.append(p1)
    return np.array(temperature), np.array(pressure)


_BASE_TEMPERATURE_K, _BASE_PRESSURE_PA = _layer_bases()
SEA_LEVEL_PRESSURE_PSF = SEA_LEVEL_PRESSURE_PA / PA_PER_PSF
SEA_LEVEL_SPEED_OF_SOUND_FPS = float(
    np.sqrt(GAMMA_AIR * GAS_CONSTANT_J_KG_K * SEA_LEVEL_TEMPERATURE_K) * FT_PER_M
)


class Atmosphere(NamedTuple):
    temperature_K: np.ndarray
    pressure_psf: np.ndarray
    density_slug_ft3: np.ndarray
    speed_of_sound_fps: np.ndarray


def geopotential_altitude_m(altitude_ft):
    """Geopotential altitude (m) of a geometric altitude (ft)."""
    h_m = np.asarray(altitude_ft, dtype=float) / FT_PER_M
    return EARTH_RADIUS_M * h_m / (EARTH_RADIUS_M + h_m)


def temperature_pressure(altitude_ft) -> tuple[np.ndarray, np.ndarray]:
    """Static temperature (K) and pressure (lbf/ft^2) at geometric altitude (ft)."""
    h = geopotential_altitude_m(altitude_ft)
    i = np.clip(np.searchsorted(_LAYER_BASE_M, h, side="right") - 1, 0, len(_LAYER_BASE_M) - 1)
    lapse = _LAPSE_K_M[i]
    t_base = _BASE_TEMPERATURE_K[i]
    dh = h - _LAYER_BASE_M[i]
    temperature = t_base + lapse * dh
    isothermal = lapse == 0.0
    safe_lapse = np.where(isothermal, 1.0, lapse)
    exponent = -G0_M_S2 / (GAS_CONSTANT_J_KG_K * safe_lapse)
    ratio = np.where(
        isothermal,
        np.exp(-G0_M_S2 * dh / (GAS_CONSTANT_J_KG_K * t_base)),
        (temperature / t_base) ** exponent,
    )
    return temperature, _BASE_PRESSURE_PA[i] * ratio / PA_PER_PSF


def speed_of_sound_fps(temperature_K):
    """Speed of sound (ft/s) at a static temperature (K)."""
    return np.sqrt(GAMMA_AIR * GAS_CONSTANT_J_KG_K * np.asarray(temperature_K)) * FT_PER_M


def isa(altitude_ft) -> Atmosphere:
    """Temperature, pressure, density and speed of sound of the 1976 standard at an altitude (ft)."""
    temperature, pressure_psf = temperature_pressure(altitude_ft)
    density_kg_m3 = pressure_psf * PA_PER_PSF / (GAS_CONSTANT_J_KG_K * temperature)
    return Atmosphere(
        temperature_K=temperature,
        pressure_psf=pressure_psf,
        density_slug_ft3=density_kg_m3 / KG_M3_PER_SLUG_FT3,
        speed_of_sound_fps=speed_of_sound_fps(temperature),
    )


def gravity_fps2(altitude_ft):
    """Gravitational acceleration (ft/s^2) at a geometric altitude, inverse-square from g0."""
    h_m = np.asarray(altitude_ft, dtype=float) / FT_PER_M
    return G0_FPS2 * (EARTH_RADIUS_M / (EARTH_RADIUS_M + h_m)) ** 2


def calibrated_airspeed_kts(mach, pressure_psf):
    """Calibrated airspeed (kt) from Mach and static pressure, subsonic isentropic relations."""
    mach = np.asarray(mach, dtype=float)
    impact_pressure = pressure_psf * ((1.0 + 0.2 * mach**2) ** 3.5 - 1.0)
    vc_fps = SEA_LEVEL_SPEED_OF_SOUND_FPS * np.sqrt(
        5.0 * ((impact_pressure / SEA_LEVEL_PRESSURE_PSF + 1.0) ** (2.0 / 7.0) - 1.0)
    )
    return vc_fps / FPS_PER_KT
