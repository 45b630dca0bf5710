"""The specification layer (harness.specs): the sheets as data, the judge's design margin against hand-worked
values, overrides that change the verdicts depending on them and no other, equivalent systems that know their limits
(a first-order response graded by nothing; a known delay graded by Table XIV), and one grading for assess, tune and
clear."""

import json
import math

import control
import numpy as np
import pandas as pd
import pytest

from harness.cli import main
from harness.flight_points import point_by_name
from harness.scenarios import scenario_by_name
from harness.specs import Case, builtin_sheets, grade_case, load_sheets
from harness.specs.judge import judge


def test_specs_json_lists_both_sheets_every_spec_with_its_source(capsys):
    assert main(["specs", "--json"]) == 0
    sheets = json.loads(capsys.readouterr().out)["sheets"]
    assert [s["name"] for s in sheets] == ["handling", "thesis"]
    for sheet in sheets:
        for spec in sheet["specs"]:
            assert {"id", "criterion", "class", "source", "boundaries", "constants"} <= set(spec)
            assert spec["class"] in ("hard", "soft", "check-only") and spec["source"]
            assert spec["source"] != "ours" or spec["reason"], spec["id"]  # ours, with its reason
            for constant in spec["constants"]:
                low, high = constant["range"]
                assert {"name", "value", "range"} <= set(constant) and low <= constant["value"] <= high
                assert constant["source"] != "ours" or constant["reason"], constant["name"]
    handling = {s["id"]: s for s in sheets[0]["specs"]}
    # Table XIV's delay, the stability margins as hard specs (MIL-F-9490D's 6 dB as the field cites it)
    assert handling["sp_delay"]["boundaries"] == {"L1": 0.10, "L2": 0.20, "L3": 0.25}
    assert {handling[k]["class"] for k in ("gain_margin_upper", "gain_margin_lower", "delay_margin")} == {"hard"}
    assert handling["gain_margin_upper"]["boundaries"] == {"limit": 6.0}
    assert handling["model_validity"]["class"] == "check-only"


def test_the_design_margin_is_conduit_s_normalised_distance():
    handling, thesis = builtin_sheets()["handling"], builtin_sheets()["thesis"]
    # Levels: 0 on the Level 1/2 boundary, -1 on the Level 2/3 one, linear between (Table XIV: 0.10, 0.20 s)
    delay = handling.specs["sp_delay"]
    for tau, verdict, margin in ((0.05, "L1", 0.5), (0.10, "L1", 0.0), (0.15, "L2", -0.5), (0.20, "L2", -1.0),
                                 (0.22, "L3", -1.2), (0.30, "L>3", -2.0)):
        v = judge(delay, handling, tau, "B")
        assert (v.verdict, v.margin) == (verdict, pytest.approx(margin)), tau
    # a band: the nearer edge; Category B damping 0.30-2.00 at Level 1, 0.20 at Level 2 below, 2.00 above
    damping = handling.specs["sp_damping"]
    assert judge(damping, handling, 0.25, "B").margin == pytest.approx(-0.5)
    assert judge(damping, handling, 1.15, "B").margin == pytest.approx(0.85 / 1.7)  # the upper edge: over the band
    assert judge(damping, handling, 1.95, "B").margin == pytest.approx(0.05 / 1.7)
    # past 2.00, an edge Level 2 shares with Level 1, a damping is already Level 3: past the Level 2/3 boundary
    beyond = judge(damping, handling, 2.07, "B")
    assert beyond.verdict == "L3" and beyond.margin == pytest.approx(-1.0 - 0.07 / 1.7)
    # CAP's floors (Category C, Figure 3): omega_sp >= 0.70 rad/s at Level 1, 0.40 at Level 2
    cap = handling.specs["sp_cap"]
    low_omega = judge(cap, handling, 1.0, "C", None, {"loes_omega_rad_s": 0.55, "n_alpha_g_rad": 5.0})
    assert low_omega.verdict == "L2" and low_omega.margin == pytest.approx((0.55 - 0.70) / 0.30)
    # a limit: (limit - value) / limit; the civil overshoot's is 30 % below 305 m
    overshoot = thesis.specs["civil_overshoot"]
    assert judge(overshoot, thesis, 7.5, "B", 20000.0).margin == pytest.approx(-0.5)
    assert judge(overshoot, thesis, 7.5, "B", 500.0).verdict == "pass"
    error = thesis.specs["steady_state_error"]
    assert judge(error, thesis, -3.0, "B").margin == pytest.approx(-0.5)  # |e| against 2 %


def _write(tmp_path, text: str):
    path = tmp_path / "my.toml"
    path.write_text(text)
    return str(path)


def test_a_specs_file_changes_the_verdicts_that_depend_on_it_and_no_other(tmp_path):
    from harness.assess.campaigns import backend_factory, run_campaigns
    from harness.assess.grading import grade_all

    runs = run_campaigns(["best-of-each"], backend_factory("native"))
    _, ours = grade_all(["best-of-each"], runs)
    company = load_sheets(_write(tmp_path, "[specs.sp_delay]\nboundaries = { L1 = 0.25, L2 = 0.30, L3 = 0.35 }\n"))
    _, theirs = grade_all(["best-of-each"], runs, company)
    keys = ["controller", "series", "point", "sheet", "spec"]
    both = ours.merge(theirs, on=keys, suffixes=("", "_company"))
    moved = both[(both["verdict"] != both["verdict_company"]) | ~np.isclose(both["margin"].astype(float),
                                                                             both["margin_company"].astype(float),
                                                                             equal_nan=True)]
    assert len(moved) and set(moved["spec"]) == {"sp_delay"} and set(moved["sheet"]) == {"handling"}
    assert (moved["verdict_company"] == "L1").any()


@pytest.mark.parametrize("text, says", [
    ("[specs.sp_delay]\nboundaries = { L1 = 0.3, L2 = 0.2, L3 = 0.25 }\n", "must grow from Level 1 to Level 3"),
    ("[specs.sp_dealy]\nclass = \"hard\"\n", "adds spec 'sp_dealy', which no sheet has"),
    ("[constants]\nvalidity_angle_deg = 30.0\n", "lies outside its own range"),
    ("[constants]\nvalidity_angel_deg = 9.0\n", "sets constant 'validity_angel_deg', which no sheet has"),
    ("[specs.sp_delay]\nwindow = \"later\"\n", "window is 'later'; accepted: campaign"),
    ("[specs]\nsp_delay = 3\n", "must be a table of fields"),
    ("not toml = [", "is not valid TOML"),
    ("[specs.mine]\nsheet = \"handling\"\ncriterion = \"x\"\nclass = \"soft\"\nsource = \"S\"\nmanoeuvre = [\"q-step\"]\n"
     "quantity = \"no_such_metric\"\nwindow = \"step\"\nsense = \"upper\"\nboundaries = { limit = 1.0 }\n",
     "quantity 'no_such_metric' is no figure the grading knows"),
    ("[specs.tracking_error]\nboundaries = { limit = -1.0 }\n", "an abs-upper limit bounds a magnitude"),
])
def test_a_bad_specs_file_is_refused_in_one_sentence_before_any_work(tmp_path, capsys, text, says):
    assert main(["specs", "--specs", _write(tmp_path, text)]) == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_a_specs_file_adds_a_company_spec_that_then_grades(tmp_path):
    sheets = load_sheets(_write(tmp_path, """
[specs.company_rise]
sheet = "handling"
criterion = "rise time within 1.2 s (a company's own)"
class = "soft"
source = "ours"
reason = "a company boundary, for the test"
manoeuvre = ["q-step"]
quantity = "rise_time_s"
window = "step"
sense = "upper"
boundaries = { limit = 1.2 }
constants = ["step_window_s"]
"""))
    assert "company_rise" in sheets["handling"].specs and "company_rise" not in sheets["thesis"].specs
    verdicts = {v.spec: v for v in grade_case(_first_order_case(1.0 / 1.2), sheets["handling"])}
    # 1 - exp(-t / T): its 10-90 % rise is T ln 9
    assert verdicts["company_rise"].value == pytest.approx(1.2 * math.log(9.0), rel=2e-3)
    assert verdicts["company_rise"].verdict == "fail"


def _first_order_case(rate_1_s: float, point_name: str = "cruise", delay_s: float = 0.0, second_order=None) -> Case:
    """A q-step's response in closed form (1 - exp(-rate t), or a python-control response), the aircraft held at
    its trim otherwise."""
    scenario = scenario_by_name("q-step")
    amplitude = scenario.amplitude_rad()
    t = np.arange(0.0, 30.0 + 1e-9, 0.01)
    after = np.clip(t - 1.0 - delay_s, 0.0, None)
    if second_order is None:
        y = 1.0 - np.exp(-rate_1_s * after)
    else:
        response_t, response = control.step_response(second_order, T=t)
        y = np.interp(after, response_t, response)
    q = np.where(t >= 1.0 + delay_s, amplitude * y, 0.0)
    zero = np.zeros_like(t)
    data = pd.DataFrame({"time_s": t, "q_rad_s": q, "q_cmd_rad_s": np.where(t >= 1.0, amplitude, 0.0),
                         "elevator_rad": zero, "alpha_rad": zero, "beta_rad": zero})
    return Case(data, scenario, point_by_name(point_name), point_name)


@pytest.mark.parametrize("rate", [1.2, 3.0])
def test_a_first_order_response_is_not_graded_by_the_equivalent_system(rate):
    """1 - exp(-rate t) fits the LOES exactly with a pole on the held zero (the issue's 1.2 and 3 /s): its second-
    order parameters are not its own, and no short-period spec grades it; tracking still does."""
    verdicts = {v.spec: v for v in grade_case(_first_order_case(rate), builtin_sheets()["handling"])}
    for spec in ("sp_damping", "sp_cap", "sp_delay"):
        assert verdicts[spec].verdict == "not-graded", (spec, verdicts[spec])
        assert "bandwidth" in verdicts[spec].reason
    assert verdicts["tracking_error"].verdict == "pass"


def test_a_known_delay_is_graded_by_table_xiv():
    """A second-order pitch response with the LOES's own zero, delayed 0.15 s: tau_e 0.15 s, Level 2 (Table XIV:
    0.10 / 0.20 / 0.25 s), margin -0.5; its damping and CAP graded beside it."""
    from harness.plant.aircraft_data import default_schedule

    point = point_by_name("cruise")
    d = default_schedule().lookup_named(point.mach, point.altitude_ft)
    zero = -d["Zw"] / (1.0 - d["Zwdot"])
    zeta, omega = 0.7, 1.5
    loes = control.tf([omega**2 / zero, omega**2], [1.0, 2 * zeta * omega, omega**2])
    verdicts = {v.spec: v for v in grade_case(_first_order_case(0.0, delay_s=0.15, second_order=loes),
                                              builtin_sheets()["handling"])}
    assert verdicts["sp_delay"].value == pytest.approx(0.15, abs=0.005)
    assert verdicts["sp_delay"].verdict == "L2" and verdicts["sp_delay"].margin == pytest.approx(-0.5, abs=0.05)
    assert verdicts["sp_damping"].value == pytest.approx(zeta, rel=0.01) and verdicts["sp_damping"].verdict == "L1"


def test_one_case_gets_the_same_margin_in_assess_tune_and_clear():
    """PI SMC at cruise: the verdicts table's margins, tune's case grading and clear's margins agree on every spec."""
    from harness.assess.campaigns import CAMPAIGNS, backend_factory, run_campaigns
    from harness.assess.clearance import Criterion, margins_of
    from harness.assess.grading import grade_all
    from harness.assess.tuning import case_verdicts

    runs = run_campaigns(["best-of-each"], backend_factory("native"))
    _, verdicts = grade_all(["best-of-each"], runs)
    series = next(s for s in CAMPAIGNS["best-of-each"].series if s.controller == "smc-pi")
    result = runs.results[series.key()][series.points.index("cruise")]
    scenario = scenario_by_name("q-step")
    assessed = verdicts[(verdicts["controller"] == "smc-pi") & (verdicts["point"] == "cruise")
                        & (verdicts["sheet"] == "handling")].set_index("spec")["margin"]
    tuned = {v["spec"]: v["margin"] for v in case_verdicts(result, scenario, "cruise", point_by_name("cruise"))["verdicts"]}
    cleared = margins_of(result, scenario, point_by_name("cruise"),
                         [Criterion(s, "handling", (s,)) for s in assessed.index])
    assert set(tuned) == set(assessed.index) == set(cleared) and len(tuned) >= 5
    for spec in assessed.index:
        if pd.isna(assessed[spec]):  # not graded: by none of the three
            assert tuned[spec] is None and cleared[spec] is None, spec
        else:
            assert tuned[spec] == float(assessed[spec]) == cleared[spec], spec
    assert pd.notna(assessed).sum() >= 4


def test_the_budget_is_never_exceeded_and_a_budget_too_small_is_refused():
    from harness.assess.clearance import Criterion, _cost, plan
    from harness.errors import HarnessError

    steps = [Criterion(s, "handling", (s,)) for s in ("sp_delay", "tracking_error")]
    margin = [Criterion("gain_margin_upper_db", "handling", ("gain_margin_upper",))]
    for criteria in (steps, steps + margin):
        for dims in (2, 4):
            smallest = sum(_cost(c, 5, 0, dims) for c in criteria)
            with pytest.raises(HarnessError, match=f"takes {smallest} runs"):
                plan(smallest - 1, criteria, dims)
            for budget in (smallest, smallest + 7, 3 * smallest + 1, 5000):
                chosen = plan(budget, criteria, dims)
                assert sum(_cost(c, m, g, dims) for c, (m, g) in zip(criteria, chosen)) <= budget


@pytest.mark.slow
def test_clear_flies_no_more_than_its_budget(capsys, tmp_path):
    assert main(["clear", "--controller", "do-smc-p", "--budget", "60", "--criteria", "sp_delay,tracking_error",
                 "--envelope", "0.5:0.85,20000:36000", "--out", str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["evaluations"] <= 60 and report["evaluations"] == report["search_runs"] + report["reproduction_runs"]
    history = pd.read_csv(tmp_path / "history.csv")
    assert len(history) == report["search_runs"]
    for row in report["criteria"]:
        if row["worst_case"] is not None:
            assert report["files"][row["criterion"]]["reproduced_margin"] == row["worst_margin"]


def test_run_reads_parameters_from_a_file_and_prints_its_verdicts(tmp_path, capsys):
    params = tmp_path / "best_params.toml"
    params.write_text('controller = "do-smc-p"\n\n[params]\nkp = 2.0\n')
    assert main(["run", "--controller", "do-smc-p", "--scenario", "q-step", "--duration-s", "12", "--params",
                 str(params), "--out", str(tmp_path), "--no-plot", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["metadata"]["controller"]["params"]["kp"] == 2.0
    assert {v["sheet"] for v in report["verdicts"]} == {"handling", "thesis"}
    assert main(["run", "--controller", "ndi-pi", "--params", str(params), "--out", str(tmp_path)]) == 2
    assert "holds parameters of 'do-smc-p', not of --controller ndi-pi" in capsys.readouterr().err


@pytest.mark.slow
def test_tune_grades_on_the_thesis_sheet_too(capsys):
    """tune --sheet thesis: the objective reads the step window both sheets share (common.toml's step_window_s)."""
    assert main(["tune", "--controller", "do-smc-p", "--param", "kp=0.5:3", "--budget", "10", "--points", "cruise",
                 "--sheet", "thesis", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["sheet"] == "thesis" and report["cost"] <= report["default_cost"]
    specs = {v["spec"] for v in report["verdicts"]["cruise"]["native"]["verdicts"]}
    assert {"t72_overshoot", "civil_settling_time"} <= specs
