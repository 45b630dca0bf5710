"""Unit conversions and physical constants used across the harness (one place)."""

import math

FT_PER_M = 1.0 / 0.3048
PA_PER_PSF = 47.88025898
KG_M3_PER_SLUG_FT3 = 515.3788184
FPS_PER_KT = 1852.0 / 3600.0 * FT_PER_M

G0_M_S2 = 9.80665  # standard gravity, US Standard Atmosphere 1976
G0_FPS2 = G0_M_S2 * FT_PER_M
EARTH_RADIUS_M = 6356766.0  # radius behind the 1976 standard's geopotential altitude

RAD_PER_DEG = math.pi / 180.0
