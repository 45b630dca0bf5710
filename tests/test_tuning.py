"""tune: differential evolution, a generation one lockstep batch, never worse than the default."""

import json

import pytest

from harness.cli import main


@pytest.mark.slow
def test_tuning_do_smc_p_s_kp_is_no_worse_than_the_thesis_s_gain(capsys, tmp_path):
    code = main(["tune", "--controller", "do-smc-p", "--param", "kp=0.2:4", "--budget", "200", "--seed", "1",
                 "--out", str(tmp_path), "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and set(report) >= {"best", "cost", "default_cost", "evaluations", "history"}
    assert report["cost"] <= report["default_cost"] and 0.2 <= report["best"]["kp"] <= 4.0
    assert report["evaluations"] <= 220 and len(report["history"]) >= 5
    for point in ("climb", "cruise", "descent", "approach"):
        for backend in ("native", "jsbsim"):
            assert report["verdicts"][point][backend]["t72_pass"] is True
    assert (tmp_path / "history.csv").is_file() and (tmp_path / "history.png").stat().st_size > 10_000


@pytest.mark.parametrize("arguments, message", [
    (["--param", "kp=4:0.2"], "give finite bounds with LOW < HIGH"),
    (["--param", "design_point=0:1"], "Parameter 'design_point' cannot be tuned; numeric parameters: k, delta"),
    (["--param", "kp"], "write it as NAME=LOW:HIGH"),
    (["--param", "kp=0.2:4", "--budget", "3"], "--budget 3 is not accepted"),
])
def test_tuning_refuses_bad_input_in_one_sentence(capsys, arguments, message):
    assert main(["tune", "--controller", "do-smc-p", *arguments]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
