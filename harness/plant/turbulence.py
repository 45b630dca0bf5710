"""Dryden turbulence of MIL-F-8785C section 3.7 for the native plant, seeded and batch-first.

Above 2,000 ft: isotropic, L_u = L_v = L_w = 1,750 ft, sigma from the standard's Figure 7 for moderate
turbulence (probability of exceedance 1e-3). Below 1,000 ft: L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
L_w = h, sigma_w = 0.1 u20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, u20 = 30 kt
(moderate). Between 1,000 and 2,000 ft the standard says nothing: lengths and intensities are blended
linearly, as JSBSim does. Numbers: ../shared/notes/handling-qualities.md.

Forming filters (omega = V Omega): H_u = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u / V) s) and
H_v = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v / V) s) / (1 + (L_v / V) s)^2 (H_w likewise), driven by
white noise of two-sided intensity pi (so that the output variance is sigma^2), discretised with the
bilinear transform at the plant's step. Lengths and intensities are fixed at the initial altitude and
airspeed of each case. Each case draws from its own generator seeded by (seed, case index), so a case's
gusts do not depend on the other cases of its batch.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from harness.errors import HarnessError
from harness.units import FPS_PER_KT

SEVERITIES = ("moderate",)
# MIL-F-8785C Figure 7, moderate (1e-3): altitude ft -> sigma ft/s
_HIGH_ALTITUDE_FT = np.array([500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0, 55000.0])
_HIGH_SIGMA_FPS = np.array([8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7])
HIGH_ALTITUDE_SCALE_FT = 1750.0
MODERATE_U20_FPS = 30.0 * FPS_PER_KT


def scales(altitude_ft: float) -> tuple[np.ndarray, np.ndarray]:
    """Turbulence lengths (ft) and intensities (ft/s) for u, v, w at an altitude (moderate)."""
    h = max(float(altitude_ft), 10.0)
    high_sigma = float(np.interp(h, _HIGH_ALTITUDE_FT, _HIGH_SIGMA_FPS))
    high = (np.full(3, HIGH_ALTITUDE_SCALE_FT), np.full(3, high_sigma))
    if h >= 2000.0:
        return high
    factor = 0.177 + 0.000823 * min(h, 1000.0)
    low_h = min(h, 1000.0)
    sigma_w = 0.1 * MODERATE_U20_FPS
    low = (np.array([low_h / factor**1.2, low_h / factor**1.2, low_h]),
           np.array([sigma_w / factor**0.4, sigma_w / factor**0.4, sigma_w]))
    if h <= 1000.0:
        return low
    blend = (h - 1000.0) / 1000.0
    return tuple((1 - blend) * a + blend * b for a, b in zip(low, high))


class _DiscreteFilter:
    def __init__(self, numerator, denominator, dt_s):
        b, a, _ = signal.cont2discrete((numerator, denominator), dt_s, method="bilinear")
        self.b, self.a = np.ravel(b), np.ravel(a)
        self.zi = np.zeros(len(self.a) - 1)

    def step(self, x: float) -> float:
        y, self.zi = signal.lfilter(self.b, self.a, [x], zi=self.zi)
        return float(y[0])


def _seed(value) -> int | list[int]:
    return int(value) if np.ndim(value) == 0 else [int(x) for x in value]


class DrydenTurbulence:
    """Gust velocities (u, v, w, ft/s, body axes taken as the Dryden axes) for N cases."""

    def __init__(self, severity: str = "moderate", seed: int = 0, case_seeds=None):
        """``case_seeds`` (one per case: an int, or a sequence of ints as numpy's generators take) replace
        the (seed, case index) seeding, so that a case draws the same gusts whatever batch it runs in."""
        if severity not in SEVERITIES:
            raise HarnessError(f"Turbulence severity '{severity}' is not available; accepted: {', '.join(SEVERITIES)} "
                               "(the only intensity table with a source here).")
        self.severity = severity
        self.seed = int(seed)
        self.case_seeds = None if case_seeds is None else [_seed(x) for x in case_seeds]

    def reset(self, altitudes_ft, tas_fps, dt_s: float) -> None:
        self.dt_s = dt_s
        self._cases = []
        for i, (h, v) in enumerate(zip(altitudes_ft, tas_fps)):
            lengths, sigmas = scales(h)
            filters = []
            for axis in range(3):
                length, sigma, tau = lengths[axis], sigmas[axis], lengths[axis] / v
                if axis == 0:
                    numerator, denominator = [sigma * math.sqrt(2 * length / (math.pi * v))], [tau, 1.0]
                else:
                    k = sigma * math.sqrt(length / (math.pi * v))
                    numerator, denominator = [k * math.sqrt(3) * tau, k], [tau * tau, 2 * tau, 1.0]
                filters.append(_DiscreteFilter(numerator, denominator, dt_s))
            seed = [self.seed, i] if self.case_seeds is None else self.case_seeds[i]
            self._cases.append((np.random.default_rng(seed), filters))
        self._noise_sigma = math.sqrt(math.pi / dt_s)

    def step(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        gusts = np.empty((3, len(self._cases)))
        for i, (rng, filters) in enumerate(self._cases):
            noise = rng.standard_normal(3) * self._noise_sigma
            gusts[:, i] = [f.step(n) for f, n in zip(filters, noise)]
        return gusts[0], gusts[1], gusts[2]

    def options(self) -> dict:
        return {"turbulence": self.severity, "seed": self.seed}
