"""Time-domain metrics of a response against its step command (plain functions, like python-control).

All take the response normalised by the demand: y = (signal - signal at the step) / step amplitude,
so 1 is the demand. Times are measured from the step; crossing times are interpolated linearly
between samples. A metric that does not exist for a response (no crossing, never settled) is None.

- delay time: first time y reaches 0.5;
- rise time: from the first 10% crossing to the first 90% crossing;
- peak time and overshoot: time and excess of the maximum above the demand (no overshoot: peak time None, overshoot 0);
- settling time (band 5% or 2% of the demand): time after which |y - 1| stays within the band to the end of the window;
- steady-state error: (1 - y) at the end of the window, in % of the demand;
- control activity: mean |surface rate| over the window in % of the rate limit.
"""

from __future__ import annotations

import math

import numpy as np

METRIC_KEYS = (
    "delay_time_s",
    "rise_time_s",
    "peak_time_s",
    "settling_time_5pct_s",
    "settling_time_2pct_s",
    "overshoot_pct",
    "steady_state_error_pct",
    "control_activity_pct",
)


def _first_crossing(t: np.ndarray, y: np.ndarray, level: float) -> float | None:
    above = np.nonzero(y >= level)[0]
    if len(above) == 0:
        return None
    k = above[0]
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1]))


def delay_time(t, y) -> float | None:
    return _first_crossing(t, y, 0.5)


def rise_time(t, y, low: float = 0.1, high: float = 0.9) -> float | None:
    t_low, t_high = _first_crossing(t, y, low), _first_crossing(t, y, high)
    return None if t_low is None or t_high is None else t_high - t_low


def overshoot_pct(y) -> float:
    return max(0.0, float(np.max(y)) - 1.0) * 100.0


def peak_time(t, y) -> float | None:
    k = int(np.argmax(y))
    return float(t[k]) if y[k] > 1.0 else None


def settling_time(t, y, band: float) -> float | None:
    outside = np.nonzero(np.abs(y - 1.0) > band)[0]
    if len(outside) == 0:
        return float(t[0])
    k = outside[-1]
    if k == len(y) - 1:
        return None
    # interpolate where |y - 1| comes back to the band between samples k and k + 1
    level = 1.0 + band if y[k] > 1.0 else 1.0 - band
    return float(t[k] + (level - y[k]) / (y[k + 1] - y[k]) * (t[k + 1] - t[k]))


def steady_state_error_pct(y) -> float:
    return (1.0 - float(y[-1])) * 100.0


def control_activity_pct(t, surface_rad, rate_limit_rad_s: float) -> float:
    rate = np.abs(np.diff(surface_rad) / np.diff(t))
    return float(np.mean(rate)) / rate_limit_rad_s * 100.0


def step_metrics(
    time_s: np.ndarray,
    signal: np.ndarray,
    command: np.ndarray,
    window_s: tuple[float, float],
    surface_rad: np.ndarray | None = None,
    rate_limit_rad_s: float | None = None,
) -> dict[str, float | None]:
    """All metrics of ``signal`` against a step of ``command`` that starts at window_s[0].

    The step amplitude is the command inside the window minus the command just before it; the
    response is normalised by it from its value at the step.
    """
    start, end = window_s
    inside = (time_s >= start - 1e-9) & (time_s <= end + 1e-9)
    before = np.nonzero(time_s < start - 1e-9)[0]
    k0 = np.nonzero(inside)[0][0]
    command_before = command[before[-1]] if len(before) else 0.0
    amplitude = float(command[k0] - command_before)
    metrics: dict[str, float | None] = dict.fromkeys(METRIC_KEYS)
    if amplitude == 0.0 or inside.sum() < 3:
        return metrics
    t = time_s[inside] - time_s[k0]
    y = (signal[inside] - signal[k0]) / amplitude
    if not np.all(np.isfinite(y)):
        return metrics
    metrics.update(
        delay_time_s=delay_time(t, y),
        rise_time_s=rise_time(t, y),
        peak_time_s=peak_time(t, y),
        settling_time_5pct_s=settling_time(t, y, 0.05),
        settling_time_2pct_s=settling_time(t, y, 0.02),
        overshoot_pct=overshoot_pct(y),
        steady_state_error_pct=steady_state_error_pct(y),
    )
    if surface_rad is not None and rate_limit_rad_s:
        metrics["control_activity_pct"] = control_activity_pct(t, surface_rad[inside], rate_limit_rad_s)
    return {k: (None if v is None or not math.isfinite(v) else v) for k, v in metrics.items()}
