"""Time-domain metrics of a response against its step command (plain functions, like python-control).

All take the response normalised by the demand: y = (signal - signal at the step) / step amplitude,
so 1 is the demand. Times are measured from the step; crossing times are interpolated linearly
between samples. A metric that does not exist for a response (no crossing, never settled) is None.

Two families, both in ``step_metrics``:

Against the demand (the tracking metrics, ``METRIC_KEYS``):

- delay time: first time y reaches 0.5;
- rise time: from the first 10% crossing to the first 90% crossing;
- peak time and overshoot: time and excess of the maximum above the demand (no overshoot: peak time None, overshoot 0);
- settling time (band 5% or 2% of the demand): time after which |y - 1| stays within the band to the end of the window;
- steady-state error: (1 - y_final) in % of the demand, y_final the mean of y over the last tenth of the window
  (``FINAL_FRACTION``: a chattering response's last sample is wherever its chatter happens to be);
- chatter: over the last quarter of the window, y less its straight-line trend; its peak-to-peak in % of the
  demand (``chatter_pp_pct``) and its frequency from the trend crossings (``chatter_hz``, None with fewer than three);
- control activity: mean |surface rate| over the window in % of the rate limit;
- time of the maximum: when y is largest in the window, however small its excess (python-control's PeakTime;
  the Table 7.2 peak time below is that time only for a distinct peak).

Against the response's own steady-state value (``STEADY_STATE_KEYS``, the definitions printed in the
thesis's Table 7.2; python-control's ``step_info`` takes the last sample for the final value, which a
chattering response makes a matter of chance):
- steady state: the response has one when it stays within +-5 % of its final value (the mean over the last
  tenth of the window, as above) over the last quarter of the window, is not still moving (``still_moving``:
  its mean slope over that quarter would carry it across the whole 5 % band within one more window length,
  ``drift_band_ratio`` > 1, and that drift over the quarter exceeds half its chatter's peak to peak there)
  and the final value has the demand's sign (``settled``); ``final_value_ratio`` is that final value over the
  demand. Without one, every metric of this family is None;
- delay, rise, overshoot and 5 % settling as above, with the final value in place of the demand;
- peak time: the time of the maximum when it exceeds the final value by more than the 5 % band; a smaller
  excess stays inside the band in which Table 7.2 calls the response settled, so there is no distinct
  peak to arrive (peak time None; the overshoot is still measured).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.specs.sheet import builtin_constant

METRIC_KEYS = (
    "delay_time_s",
    "rise_time_s",
    "peak_time_s",
    "settling_time_5pct_s",
    "settling_time_2pct_s",
    "overshoot_pct",
    "steady_state_error_pct",
    "control_activity_pct",
    "chatter_pp_pct",
    "chatter_hz",
    "time_of_maximum_s",
)
STEADY_STATE_KEYS = (
    "settled",
    "still_moving",
    "drift_band_ratio",
    "final_value_ratio",
    "delay_time_ss_s",
    "rise_time_ss_s",
    "peak_time_ss_s",
    "settling_time_5pct_ss_s",
    "overshoot_ss_pct",
)
ALL_METRIC_KEYS = METRIC_KEYS + STEADY_STATE_KEYS


@dataclass(frozen=True)
class ResponseRules:
    """How a response's steady state is read: within ``settled_band`` of its final value (the mean over the last
    ``final_fraction`` of the window) over the last ``settled_fraction`` of it, and not still moving (a drift over
    one more window above ``still_moving_ratio`` settled bands). The values are a specification sheet's
    constants (harness/specs/sheets/common.toml), never this module's."""

    settled_band: float
    settled_fraction: float
    final_fraction: float
    still_moving_ratio: float

    @classmethod
    def of(cls, sheet) -> "ResponseRules":
        """The rules of a specification sheet (harness.specs.Sheet)."""
        return cls(*(sheet.constant(name) for name in ("settled_band", "settled_fraction", "final_fraction",
                                                       "still_moving_ratio")))


DEFAULT_RULES = ResponseRules(*(builtin_constant(name) for name in ("settled_band", "settled_fraction",
                                                                    "final_fraction", "still_moving_ratio")))
SETTLED_BAND = DEFAULT_RULES.settled_band  # the built-in sheets' values, for the modules that quote them
SETTLED_FRACTION = DEFAULT_RULES.settled_fraction
FINAL_FRACTION = DEFAULT_RULES.final_fraction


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


def final_mean(y, rules: ResponseRules = DEFAULT_RULES) -> float:
    """The mean of y over the last ``final_fraction`` of its (evenly spaced) samples."""
    n = max(1, int(round(rules.final_fraction * len(y))))
    return float(np.mean(y[-n:]))


def steady_state_error_pct(y, rules: ResponseRules = DEFAULT_RULES) -> float:
    return (1.0 - final_mean(y, rules)) * 100.0


def _last_quarter_trend(t, y, rules: ResponseRules = DEFAULT_RULES):
    """The samples of the last ``settled_fraction`` of the window, their straight-line trend (slope, intercept,
    time from the first of them) and the residual about it; None with fewer than three samples."""
    last = t >= t[0] + (1.0 - rules.settled_fraction) * (t[-1] - t[0])
    tt, yy = t[last], y[last]
    if len(tt) < 3:
        return None
    slope, intercept = np.polyfit(tt - tt[0], yy, 1)
    return tt, yy, slope, intercept, yy - (intercept + slope * (tt - tt[0]))


def chatter(t, y, trend=None, rules: ResponseRules = DEFAULT_RULES) -> tuple[float, float | None]:
    """Peak-to-peak (% of the demand) and frequency (Hz) of y about its straight-line trend over the last
    SETTLED_FRACTION of the window; the frequency from the trend crossings, counted with a hysteresis of a
    tenth of the half peak-to-peak (None with fewer than three). ``trend``: _last_quarter_trend's, if at hand."""
    trend = _last_quarter_trend(t, y, rules) if trend is None else trend
    if trend is None:
        return 0.0, None
    tt, _, _, _, residual = trend
    outside = np.abs(residual) > 0.05 * float(np.ptp(residual))
    side, when = np.sign(residual[outside]), tt[outside]
    changes = np.nonzero(np.diff(side))[0]
    # half a period between successive crossings: (crossings - 1) half-periods from the first to the last
    frequency = ((len(changes) - 1) / (2.0 * (when[changes[-1] + 1] - when[changes[0] + 1]))
                 if len(changes) >= 3 else None)
    return float(np.ptp(residual)) * 100.0, frequency


def drift_band_ratio(t, y, trend=None, rules: ResponseRules = DEFAULT_RULES) -> float | None:
    """How far y's mean slope over the last SETTLED_FRACTION (a straight-line fit) would carry it in one more
    window length, over the whole SETTLED_BAND of its final value: above 1, it is still moving (``still_moving``)
    unless that drift hides in its own chatter. None with fewer than three samples in the quarter."""
    trend = _last_quarter_trend(t, y, rules) if trend is None else trend
    if trend is None:
        return None
    return float(abs(trend[2]) * (t[-1] - t[0]) / max(rules.settled_band * abs(final_mean(y, rules)), 1e-12))


def still_moving(t, y, trend=None, rules: ResponseRules = DEFAULT_RULES) -> bool:
    """Whether y is still moving at the end of the window: its drift_band_ratio is above 1, and its drift over
    the last SETTLED_FRACTION (slope times the quarter's length) exceeds its chatter's half peak-to-peak about the
    trend there: a smaller drift is not told from the chatter (a sign-function SMC's 5-12 % chatter over a 5 s
    pulse's last 1.25 s tilts a straight-line fit either way)."""
    trend = _last_quarter_trend(t, y, rules) if trend is None else trend
    ratio = drift_band_ratio(t, y, trend, rules)
    if trend is None or ratio is None or ratio <= rules.still_moving_ratio:
        return False
    tt, _, slope, _, residual = trend
    return bool(abs(slope) * (tt[-1] - tt[0]) > 0.5 * float(np.ptp(residual)))


def final_value(t, y, moving: bool, rules: ResponseRules = DEFAULT_RULES) -> float | None:
    """The response's steady-state value (in units of the demand), or None if it has none: it must stay
    within SETTLED_BAND of its final mean (final_mean) over the last SETTLED_FRACTION of the window, not be
    still moving (``moving``, still_moving's answer), and that mean must have the demand's sign."""
    y_final = final_mean(y, rules)
    if not y_final > 0.0 or moving:
        return None
    last = t >= t[0] + (1.0 - rules.settled_fraction) * (t[-1] - t[0])
    return y_final if np.all(np.abs(y[last] - y_final) <= rules.settled_band * y_final) else None


def steady_state_metrics(t, y, trend=None, rules: ResponseRules = DEFAULT_RULES) -> dict[str, float | bool | None]:
    """The Table 7.2 quantities of a response y (normalised by the demand) against its own final value
    (``trend``: _last_quarter_trend's, if at hand)."""
    trend = _last_quarter_trend(t, y, rules) if trend is None else trend
    metrics: dict[str, float | bool | None] = dict.fromkeys(STEADY_STATE_KEYS)
    metrics["still_moving"] = still_moving(t, y, trend, rules)
    metrics["drift_band_ratio"] = drift_band_ratio(t, y, trend, rules)
    y_final = final_value(t, y, metrics["still_moving"], rules)
    metrics["settled"] = y_final is not None
    if y_final is None:
        return metrics
    z = y / y_final
    overshoot = overshoot_pct(z)
    metrics.update(final_value_ratio=y_final, delay_time_ss_s=delay_time(t, z), rise_time_ss_s=rise_time(t, z),
                   peak_time_ss_s=peak_time(t, z) if overshoot > 100.0 * rules.settled_band else None,
                   settling_time_5pct_ss_s=settling_time(t, z, rules.settled_band), overshoot_ss_pct=overshoot)
    return metrics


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
    rules: ResponseRules = DEFAULT_RULES,
) -> dict[str, float | None]:
    """All metrics (``ALL_METRIC_KEYS``) of ``signal`` against a step of ``command`` that starts at window_s[0].

    The step amplitude is the command inside the window minus the command just before it; the
    response is normalised by it from its value at the step.
    """
    start, end = window_s
    inside = (time_s >= start - 1e-9) & (time_s <= end + 1e-9)
    metrics: dict[str, float | bool | None] = dict.fromkeys(ALL_METRIC_KEYS)
    if inside.sum() < 3:  # a run that stopped before (or just after) the step: nothing to measure
        return metrics
    before = np.nonzero(time_s < start - 1e-9)[0]
    k0 = np.nonzero(inside)[0][0]
    command_before = command[before[-1]] if len(before) else 0.0
    amplitude = float(command[k0] - command_before)
    if amplitude == 0.0:
        return metrics
    t = time_s[inside] - time_s[k0]
    y = (signal[inside] - signal[k0]) / amplitude
    if not np.all(np.isfinite(y)):
        return metrics
    trend = _last_quarter_trend(t, y, rules)  # once, for the steady-state test and the chatter
    metrics.update(
        delay_time_s=delay_time(t, y),
        rise_time_s=rise_time(t, y),
        peak_time_s=peak_time(t, y),
        settling_time_5pct_s=settling_time(t, y, 0.05),
        settling_time_2pct_s=settling_time(t, y, 0.02),
        overshoot_pct=overshoot_pct(y),
        time_of_maximum_s=float(t[int(np.argmax(y))]),
        steady_state_error_pct=steady_state_error_pct(y, rules),
        **steady_state_metrics(t, y, trend, rules),
    )
    metrics["chatter_pp_pct"], metrics["chatter_hz"] = chatter(t, y, trend, rules)
    if surface_rad is not None and rate_limit_rad_s:
        metrics["control_activity_pct"] = control_activity_pct(t, surface_rad[inside], rate_limit_rad_s)
    return {k: (v if v is None or isinstance(v, bool) or math.isfinite(v) else None) for k, v in metrics.items()}
