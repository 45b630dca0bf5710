"""Clearance (harness.assess.clearance, b747-harness clear): the worst case of a criterion found by search is a
case (re-flown alone it gives the same margin to the last digit), the thesis's sign SMC is not cleared on its
steady-state error, and on a small space the search finds a brute-force grid's worst cell or a worse case."""

import json

import numpy as np
import pytest

from controllers import make_controller
from harness.assess.clearance import Space, evaluate, search, vector, worst
from harness.cli import main
from harness.scenarios import scenario_by_name


@pytest.mark.slow
def test_the_sign_smc_is_not_cleared_on_its_error_and_its_worst_case_is_a_case(tmp_path, capsys):
    """At the documented maximum seed, with two criteria (each searched from its own seed, modulo 2**32)."""
    assert main(["clear", "--controller", "smc-sign", "--budget", "40", "--seed", "4294967295", "--criteria",
                 "steady_state_error_pct,overshoot_ss_pct", "--out", str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) >= {"controller", "scenario", "budget", "evaluations", "seed", "space", "criteria", "files"}
    error = next(c for c in report["criteria"] if c["criterion"] == "steady_state_error_pct")
    # a design margin (harness.specs.judge): -1 is twice the 2 % limit off, -2 the sheet's worst (no steady state)
    assert error["cleared"] is False and error["worst_margin"] <= -1.0 and report["evaluations"] <= 40
    assert set(error["worst_case"]) == {"mach", "altitude_ft", "scales", "seed"}
    # re-flown alone, through the Python API, the worst case gives its margin to the last digit
    space = Space(tuple(report["space"]["mach"]), tuple(report["space"]["altitude_ft"]))
    (again,) = evaluate(lambda: make_controller("smc-sign"), space, scenario_by_name("q-step"),
                        np.array([vector(space, error["worst_case"])]))
    assert again["margins"]["steady_state_error_pct"] == error["worst_margin"]
    assert report["files"]["steady_state_error_pct"]["reproduced_margin"] == error["worst_margin"]
    assert (tmp_path / "worst_steady_state_error_pct.csv").is_file() and (tmp_path / "map.png").is_file()


@pytest.mark.slow
def test_the_search_finds_the_grid_s_worst_cell_or_a_worse_case():
    """Mach 0.5-0.85 x 20,000-36,000 ft, do-smc-p: a 10 x 10 grid (100 runs) against a search of about 100."""
    scenario = scenario_by_name("q-step")
    space = Space((0.5, 0.85), (20000.0, 36000.0))
    law = lambda: make_controller("do-smc-p")  # noqa: E731
    mach, altitude = np.meshgrid(np.linspace(0.5, 0.85, 10), np.linspace(20000.0, 36000.0, 10))
    grid = evaluate(law, space, scenario, np.column_stack([mach.ravel(), altitude.ravel()]))
    for criterion in ("overshoot_ss_pct",):
        found = search(law, space, scenario, 100, 1, [criterion])
        assert len(found["records"]) <= 110
        assert worst(found["records"], criterion)["margins"][criterion] <= worst(grid, criterion)["margins"][criterion]


def test_clear_refuses_bad_input_before_any_work(capsys):
    for arguments, says in ((["--envelope", "0.1:0.5,0:1000"], "is not a box inside the data envelope"),
                            (["--uncertainty", "Mq=2"], "give a fraction above 0 and below 1"),
                            (["--uncertainty", "Mxx=0.1"], "NAME one of"),
                            (["--criteria", "looks"], "--criteria names 'looks'"),
                            (["--budget", "5"], "--budget 5 is too small for these criteria"),
                            (["--budget", "0"], "--budget 0 is not accepted"),
                            (["--criteria", "tracking_error,tracking_error"], "names tracking_error twice"),
                            (["--criteria", "marginsx"], "--criteria names 'marginsx'"),
                            (["--criteria", "tracking_error,handling:tracking_error"], "as tracking_error too")):
        assert main(["clear", "--controller", "do-smc-p", *arguments]) == 2
        assert says in capsys.readouterr().err


@pytest.mark.slow
def test_a_clearance_on_a_dask_cluster_flies_the_same_cases_to_the_same_margins(tmp_path):
    import pandas as pd

    """Under turbulence too: the seed is searched, and each case flies the same gusts either way."""
    common = ["clear", "--controller", "do-smc-p", "--envelope", "0.5:0.85,20000:36000", "--budget", "20", "--seed",
              "3", "--criteria", "overshoot_ss_pct", "--turbulence", "moderate", "--json"]
    assert main([*common, "--out", str(tmp_path / "here")]) == 0
    assert main([*common, "--scheduler", "local", "--workers", "2", "--out", str(tmp_path / "dask")]) == 0
    here, dask = (pd.read_csv(tmp_path / name / "history.csv") for name in ("here", "dask"))
    assert len(here) >= 15 and here.equals(dask) and here["seed"].nunique() > 1
    worst = json.loads((tmp_path / "here" / "worst_overshoot_ss_pct.json").read_text())
    assert worst["status"] in ("ok", "outside-model")


@pytest.mark.slow
def test_the_gain_margins_are_cleared_against_6_db_and_their_worst_case_reproduces(tmp_path, capsys):
    """do-smc-p's upper gain margin is a few dB (docs/assessment.md: +2.6 dB at cruise), under MIL-F-9490D's 6 dB:
    not cleared; the worst case's margin search, flown again alone, gives the same margin."""
    assert main(["clear", "--controller", "do-smc-p", "--envelope", "0.5:0.85,20000:36000", "--criteria",
                 "gain_margin_upper_db", "--budget", "240", "--seed", "2", "--out", str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    upper = next(c for c in report["criteria"] if c["criterion"] == "gain_margin_upper_db")
    # the design margin (upper GM - 6 dB) / 6 dB: between -1 (no margin) and 0 (6 dB)
    assert upper["limit"] == 6.0 and upper["cleared"] is False and -1.0 < upper["worst_margin"] < 0.0
    assert report["files"]["gain_margin_upper_db"]["reproduced_margin"] == upper["worst_margin"]
    assert report["evaluations"] <= 240  # a margin search is up to 40 runs a case: the budget holds them
