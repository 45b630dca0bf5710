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


def _discrete(numerator, denominator, dt_s) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear-transform coefficients (b, a), normalised to a[0] = 1 as scipy's lfilter does."""
    from scipy import signal  # imported here: a plant without turbulence starts without it

    b, a, _ = signal.cont2discrete((numerator, denominator), dt_s, method="bilinear")
    b, a = np.ravel(b), np.ravel(a)
    return (b / a[0], a / a[0]) if a[0] != 1.0 else (b, a)


class _FilterBank:
    """One forming filter per case (same order, coefficients per case), advanced for all cases at once in
    the transposed direct form II, operation for operation as scipy's lfilter."""

    def __init__(self, coefficients: list[tuple[np.ndarray, np.ndarray]]):
        self.b = np.array([b for b, _ in coefficients]).T  # (order + 1, N)
        self.a = np.array([a for _, a in coefficients]).T
        self.z = np.zeros((self.b.shape[0] - 1, self.b.shape[1]))

    def step(self, x: np.ndarray) -> np.ndarray:
        b, a, z = self.b, self.a, self.z
        y = z[0] + b[0] * x
        for n in range(len(z) - 1):
            z[n] = z[n + 1] + x * b[n + 1] - y * a[n + 1]
        z[-1] = x * b[-1] - y * a[-1]
        return y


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
        coefficients: list[list] = [[], [], []]  # per axis, per case
        self._generators = []
        for i, (h, v) in enumerate(zip(altitudes_ft, tas_fps)):
            lengths, sigmas = scales(h)
            for axis in range(3):
                length, sigma, tau = lengths[axis], sigmas[axis], lengths[axis] / v
                if axis == 0:
                    numerator, denominator = [sigma * math.sqrt(2 * length / (math.pi * v))], [tau, 1.0]
                else:
                    k = sigma * math.sqrt(length / (math.pi * v))
                    numerator, denominator = [k * math.sqrt(3) * tau, k], [tau * tau, 2 * tau, 1.0]
                coefficients[axis].append(_discrete(numerator, denominator, dt_s))
            seed = [self.seed, i] if self.case_seeds is None else self.case_seeds[i]
            self._generators.append(np.random.default_rng(seed))
        self._filters = [_FilterBank(axis) for axis in coefficients]
        self._noise_sigma = math.sqrt(math.pi / dt_s)

    def step(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        noise = np.array([rng.standard_normal(3) for rng in self._generators]).T * self._noise_sigma
        u, v, w = (bank.step(n) for bank, n in zip(self._filters, noise))
        return u, v, w

    def options(self) -> dict:
        return {"turbulence": self.severity, "seed": self.seed}
