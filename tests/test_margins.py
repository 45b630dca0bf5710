"""Stability margins: the loop broken at an actuator's input, linear (python-control) and nonlinear."""

import json
import math

import numpy as np
import pytest

from controllers import make_controller
from harness.assess.margins import GAIN_LIMIT, MARGINS, ROUNDS, LoopBreak, _Bracket, linear_margins
from harness.cli import main
from harness.flight_points import point_by_name
from harness.plant.native import NativeBackend
from harness.runner import simulate
from harness.scenarios import scenario_by_name


def test_linear_margins_of_a_third_order_loop_match_the_closed_form():
    import control

    loop = control.tf([2.0], [1.0, 3.0, 3.0, 1.0])  # 2 / (s + 1)^3: phase -180 deg at sqrt(3), |L| there 1/4
    margins = linear_margins(loop)
    assert margins["gain_margin_db"]["upper"] == pytest.approx(20 * math.log10(4.0))
    w = math.sqrt(2.0 ** (2 / 3) - 1.0)  # |L(jw)| = 1
    phase = 180.0 - 3 * math.degrees(math.atan(w))
    assert margins["crossover_rad_s"] == pytest.approx(w) and margins["phase_margin_deg"] == pytest.approx(phase)
    assert margins["delay_margin_s"] == pytest.approx(math.radians(phase) / w)


def test_the_loop_break_scales_and_delays_its_channel_only():
    scenario = scenario_by_name("q-step", {"start_s": 0.2})
    points = [point_by_name("cruise")] * 3
    plain = simulate(NativeBackend(), make_controller("pitch-rate-feedback"), scenario, points[:1], duration_s=1.0)[0]
    broken = simulate(NativeBackend(), LoopBreak(make_controller("pitch-rate-feedback"), "elevator", [1.0, 2.0, 1.0],
                                                 [0.0, 0.0, 0.05]), scenario, points, duration_s=1.0)
    command = plain.data["elevator_cmd_rad"].to_numpy()
    assert np.array_equal(broken[0].data["elevator_cmd_rad"].to_numpy(), command)
    assert np.array_equal(broken[1].data["elevator_cmd_rad"].to_numpy()[:22], 2.0 * command[:22])  # before q moves
    delayed = broken[2].data["elevator_cmd_rad"].to_numpy()
    assert np.all(delayed[:5] == 0.0) and np.array_equal(delayed[5:22], command[:17])  # 0.05 s = 5 steps later


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["pitch-rate-feedback", "cstar", "ndi-pi", "do-smc-p"])
def test_margins_are_finite_at_cruise_and_a_linear_law_s_agree(capsys, tmp_path, controller):
    """The nonlinear search against python-control's margins of the law's own L(s). Measured at cruise:
    pitch-rate-feedback +25.6 dB / 0.696 s against +23.1 dB / 0.670 s; C* 0.432 s against 0.419 s (its gain
    margin, +16 dB against +20 dB, is cut by the actuator's rate limit, which the linear loop leaves out).
    Past its linear gain margin pitch-rate-feedback's loop rides the elevator's rate limit in an oscillation of
    constant amplitude, which the stability test (harness.assess.margins) does not count as growing: its
    nonlinear upper margin lies above the linear one, by at most 3 dB."""
    assert main(["margins", "--controller", controller, "--point", "cruise", "--out", str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["method"] == "nonlinear" and report["channel"] == "elevator"
    assert report["gain_margin_db"]["upper"] > 0 and 0 < report["delay_margin_s"] < 3
    if controller in ("pitch-rate-feedback", "cstar"):
        linear = report["linear"]
        assert report["delay_margin_s"] == pytest.approx(linear["delay_margin_s"], rel=0.10)
        assert sorted(p.name for p in tmp_path.iterdir()) == [f"{controller}_cruise_elevator_bode.png",
                                                             f"{controller}_cruise_elevator_nichols.png"]
    if controller == "pitch-rate-feedback":
        linear_upper = report["linear"]["gain_margin_db"]["upper"]
        assert linear_upper - 0.5 <= report["gain_margin_db"]["upper"] <= linear_upper + 3.0


def test_margins_refuse_bad_input_in_one_sentence(capsys):
    assert main(["margins", "--controller", "do-smc-p", "--channel", "flap"]) == 2
    assert "--channel flap is not accepted; accepted: elevator, aileron, rudder" in capsys.readouterr().err
    assert main(["margins", "--controller", "do-smc-p", "--backend", "xplane"]) == 2
    assert "xplane" in capsys.readouterr().err


def test_a_law_unstable_unaltered_has_no_margins_and_says_how(capsys):
    assert main(["margins", "--controller", "pi-placement", "--point", "climb"]) == 2
    err = capsys.readouterr().err
    assert "Controller 'pi-placement' does not pass the stability test on its q-step at climb even unaltered: it " \
           "stops as diverged at 7.96 s (alpha 45.1" in err and "Traceback" not in err


@pytest.mark.parametrize("edge", [1.3, 7.3, 64.0])
def test_the_search_closes_on_the_edge_of_a_known_stability_boundary(edge):
    """Driven by a known boundary (stable below ``edge``), each margin's bracket ends on the last stable value
    within the stated resolution, 100^(1/125) in gain (0.32 dB) and 3/125 s in delay."""
    brackets = {name: _Bracket(nominal, far, geometric) for name, nominal, far, geometric in MARGINS}
    boundary = {"upper": lambda v: v < edge, "lower": lambda v: v > 1.0 / edge, "delay": lambda v: v < edge / 30.0}
    for _ in range(ROUNDS):
        for name, bracket in brackets.items():
            values = bracket.trials()
            bracket.update(values, [None if boundary[name](v) else "unstable" for v in values])
    resolution = GAIN_LIMIT ** (1 / 125)
    assert edge / resolution <= brackets["upper"].margin < edge
    assert 1.0 / edge < brackets["lower"].margin <= resolution / edge
    assert edge / 30.0 - 3.0 / 125 <= brackets["delay"].margin < edge / 30.0


def test_a_range_stable_throughout_has_no_margin_within_it():
    bracket = _Bracket(1.0, GAIN_LIMIT, True)
    for _ in range(ROUNDS):
        values = bracket.trials()
        bracket.update(values, [None] * len(values))
    assert bracket.margin is None and bracket.rounds == ROUNDS and len(bracket.trials()) == 0


def test_the_pi_law_s_loop_is_its_state_feedback_with_the_integral_in_continuous_time():
    """L(s) of pi-placement against the same loop written out by hand: elevator = -(Kw w + (Kq - Ki/s) q)
    through the actuator and the linearised airframe, at a few frequencies."""
    import control

    from harness.linear import linearise
    from harness.plant.actuators import actuator_specs

    law = make_controller("pi-placement")
    point = point_by_name("cruise")
    loop = law.loop_transfer(point, "elevator")
    model = linearise(point)[0]
    spec = actuator_specs()["elevator"]
    for w in (0.05, 0.5, 2.0, 10.0):
        s = 1j * w
        per_elevator = np.linalg.solve(s * np.eye(4) - model.a, model.b[:, 0])  # [u w q theta] per elevator
        actuator = np.polyval(spec.numerator, s) / np.polyval(spec.denominator, s)
        p = law.params
        by_hand = actuator * (p["Kw"] * per_elevator[1] + (p["Kq"] - p["Ki"] / s) * per_elevator[2])
        assert complex(control.evalfr(loop, s)) == pytest.approx(by_hand, rel=1e-9)
