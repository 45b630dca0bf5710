"""Every bad value gets one sentence naming it and exit status 2, before any work (one test a class)."""

import pytest

from harness.cli import main

TUNE = ["tune", "--controller", "ndi-pi", "--param", "Kp=1:2"]


@pytest.mark.parametrize(("arguments", "says"), [
    # repeated or contradictory, where the last one used to win silently
    ([*TUNE, "--param", "Kp=2:3"], "--param Kp is given twice"),
    ([*TUNE, "--fixed", "Kp=3"], "Kp is given both as --param (tuned) and --fixed"),
    ([*TUNE, "--points", "cruise,cruise"], "--points names cruise twice"),
    ([*TUNE, "--samples", "4", "--derivatives", "Mde=0.1,Mde=0.3"], "--derivatives Mde is given twice"),
    (["run", "--controller", "ndi-pi", "--param", "Kp=1", "--param", "Kp=2"], "--param Kp is given twice"),
    # out of range, empty, or shaped like a number only to Python
    ([*TUNE, "--seed", "-1"], "--seed -1 is not accepted"),
    ([*TUNE, "--points", ",,,"], "--points ',,,' names no point"),
    ([*TUNE, "--samples", "40000000", "--derivatives", "Mde=0.1"], "--samples 40000000 is not accepted"),
    (["run", "--duration-s", "1e-300"], "shorter than the step of 0.01 s"),
    (["run", "--controller", "ndi-pi", "--param", "Kp=\uff11\uff12"], "is not a number"),
    (["run", "--controller", "ndi-pi", "--param", "Kp=1_000"], "is not a number"),
    (["run", "--scenario", "q-step", "--scenario-param", "amplitude_deg_s=1_0"], "is not a number"),
    (["linear", "--point", "cruise", "--backend", "jsbsim", "--aircraft-root", ""], "--aircraft-root is empty"),
    (["margins", "--controller", "ndi-pi", "--channel", ""], "--channel is empty"),
    (["run", "--out", ""], "--out is empty"),
], ids=lambda value: value[0] if isinstance(value, list) else None)
def test_a_bad_value_is_one_sentence_and_exit_2(capsys, tmp_path, arguments, says):
    assert main([*arguments]) == 2
    error = capsys.readouterr().err
    assert says in error and error.count("\n") == 1 and "Traceback" not in error


@pytest.mark.parametrize("arguments", [
    ["clear", "--controller", "ndi-pi", "--budget", "\uff12\uff10\uff10"],
    ["clear", "--controller", "ndi-pi", "--budget", "1_000"],
    ["linear", "--altitude-ft", "20000", "--mach", "0.\uff18"], ["linear", "--mach", "0.8", "--altitude-ft", "20_000"],
    ["run", "--duration-s", "1_0"], ["run", "--seed", "\uff11"], ["crosscheck", "--duration-s", "\uff15"],
    ["assess", "--substeps", "1_0"], ["run", "--dt-s", "nan"],
    *[[command, "--controller", "ndi-pi", "--time-limit-s", limit]
      for command in ("margins", "tune", "clear", "crosscheck", "run") for limit in ("nan", "-1", "0", "inf", "-4.5")],
], ids=" ".join)
def test_a_number_is_ascii_decimal_and_a_limit_above_zero(capsys, arguments):
    """Every command's numbers go through one parser (harness.cli.numbers): what Python's float and int read
    beyond ASCII decimal notation is refused, in argparse's one sentence naming the option and the value."""
    with pytest.raises(SystemExit) as ended:
        main(arguments)
    assert ended.value.code == 2
    error = capsys.readouterr().err
    assert f"argument {arguments[-2]}: '{arguments[-1]}' is not" in error and error.count("\n") == 1


def test_a_sweep_spec_nested_past_reason_is_refused(tmp_path, capsys):
    spec = tmp_path / "deep.toml"
    spec.write_text('[sweep]\nname = "x"\nseed = ' + "[" * 4000 + "]" * 4000 + "\n")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert "nests its arrays or tables too deep" in capsys.readouterr().err


@pytest.mark.parametrize(("text", "says"), [("time_s,q_rad_s\n", "holds 0 sample(s)"),
                                            ("time_s,q_rad_s\n0,0\n0.01,abc\n", "no number in q_rad_s at data row 2"),
                                            ("time_s,q_rad_s\n0,0\n0.01,0.1\n0.02,\n", "no number in q_rad_s at data row 3"),
                                            ("time_s,q_rad_s\n0,0\n0.01,0.012", "ends inside its last line")])
def test_plot_refuses_a_run_it_cannot_draw(tmp_path, capsys, text, says):
    run = tmp_path / "run.csv"
    run.write_text(text)
    assert main(["plot", str(run), "--signals", "q_rad_s", "--out", str(tmp_path / "p.png")]) == 2
    assert says in capsys.readouterr().err and not (tmp_path / "p.png").exists()
