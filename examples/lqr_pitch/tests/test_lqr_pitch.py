"""The example plug-in's own test: it tracks a pitch-rate step at cruise without steady-state error."""

import numpy as np

from harness.flight_points import point_by_name
from harness.plant.native import NativeBackend
from harness.runner import simulate
from harness.scenarios import scenario_by_name
from lqr_pitch import LQRPitchRate


def test_tracks_a_pitch_rate_step():
    result = simulate(NativeBackend(), LQRPitchRate(), scenario_by_name("q-step"), [point_by_name("cruise")], 20.0)[0]
    assert result.status == "ok"
    assert abs(result.metrics["steady_state_error_pct"]) < 5.0
    assert result.metrics["rise_time_s"] < 5.0
    assert LQRPitchRate().gain.shape == (3,) and np.all(np.isfinite(LQRPitchRate().gain))
