"""Outside controllers: the three ways in, the broken ones refused or contained, the example graded."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from controllers import make_controller
from harness.cli import main
from harness.errors import HarnessError
from harness.flight_points import point_by_name
from harness.plant.native import NativeBackend
from harness.runner import simulate
from harness.scenarios import scenario_by_name
from harness.sweep.run import run_sweep
from harness.sweep.spec import parse_spec

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "lqr_pitch"
EXAMPLE_FILE = f"{EXAMPLE / 'lqr_pitch' / '__init__.py'}:LQRPitchRate"


@pytest.fixture
def example_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE))


@pytest.fixture
def installed_example(tmp_path, monkeypatch, example_on_path):
    """The example as an installed distribution: its metadata and entry point on sys.path."""
    info = tmp_path / "b747_lqr_pitch-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: b747-lqr-pitch\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text("[b747_harness.controllers]\nlqr-pitch = lqr_pitch:LQRPitchRate\n")
    monkeypatch.syspath_prepend(str(tmp_path))


def _run(controller, duration_s=3.0, **kw):
    return simulate(NativeBackend(), controller, scenario_by_name("q-step"), [point_by_name("cruise")], duration_s,
                    **kw)[0]


def test_loaded_by_module_path(example_on_path):
    controller = make_controller("lqr_pitch:LQRPitchRate", {"q_weight": 10})
    assert controller.params["q_weight"] == 10.0
    assert _run(controller).status == "ok"


def test_loaded_by_file_path():
    assert _run(make_controller(EXAMPLE_FILE)).status == "ok"


def test_loaded_as_an_installed_plug_in_and_listed(installed_example, capsys):
    assert _run(make_controller("lqr-pitch")).status == "ok"
    assert main(["controllers", "--json"]) == 0
    listing = {e["name"]: e for e in json.loads(capsys.readouterr().out)}
    assert listing["lqr-pitch"]["source"] == "plug-in" and listing["ndi-pi"]["source"] == "built-in"
    assert listing["lqr-pitch"]["parameters"] == {"design_point": "cruise", "q_weight": 20.0, "integral_weight": 400.0}


def test_parameters_are_validated_by_the_plug_ins_declaration(example_on_path):
    with pytest.raises(HarnessError, match="Parameter q_weight=-1 of controller 'lqr-pitch' must be positive"):
        make_controller("lqr_pitch:LQRPitchRate", {"q_weight": -1})
    with pytest.raises(HarnessError, match="has no parameter 'r_weight'"):
        make_controller("lqr_pitch:LQRPitchRate", {"r_weight": 1})


def _plugin(tmp_path, body: str) -> str:
    path = tmp_path / "broken.py"
    path.write_text("import numpy as np, time\nfrom controllers.base import Controller\n"
                    "from harness.plant.actuators import Surfaces\n" + body)
    return f"{path}:Broken"


@pytest.mark.parametrize("body, message", [
    ("import not_a_module\nclass Broken(Controller): pass\n", "failed to import: ModuleNotFoundError"),
    ("class Broken:\n    name = 'broken'\n", "lacks the controller interface: no update"),
    ("Broken = 3\n", "is not a class"),
])
def test_broken_plug_ins_are_refused_in_one_sentence(tmp_path, capsys, body, message):
    reference = _plugin(tmp_path, body)
    with pytest.raises(HarnessError, match=message):
        make_controller(reference)
    assert main(["run", "--controller", reference, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message.split(":")[0] in err and err.count("\n") == 1 and "Traceback" not in err


RUNTIME_FAILURES = {
    "raises": ("    def update(self, t, state, command):\n        raise RuntimeError('sensor lost')\n",
               "controller-error", "raised RuntimeError in update: sensor lost"),
    "shape": ("    def update(self, t, state, command):\n        return Surfaces(np.zeros(3), np.zeros(3), np.zeros(3))\n",
              "controller-error", "not three arrays of shape (1,)"),
    "pair": ("    def update(self, t, state, command):\n        return (np.zeros(1), np.zeros(1))\n",
             "controller-error", "not three arrays"),
    "nan": ("    def update(self, t, state, command):\n        return Surfaces(np.full(1, np.nan), np.zeros(1), np.zeros(1))\n",
            "nonfinite-command", "non-finite surface command"),
    "blocks": ("    def update(self, t, state, command):\n        time.sleep(30)\n",
               "timeout", "did not finish within the time limit of 1 s"),
}


@pytest.mark.parametrize("failure", list(RUNTIME_FAILURES))
def test_runtime_failures_stop_the_case_with_a_reason(tmp_path, failure):
    body, status, reason = RUNTIME_FAILURES[failure]
    reference = _plugin(tmp_path, "class Broken(Controller):\n    name = 'broken'\n" + body)
    result = _run(make_controller(reference), time_limit_s=1.0)
    assert result.status == status
    assert reason in result.stop["reason"] and "'broken'" in result.stop["reason"]


def test_in_a_sweep_a_failing_plug_in_case_is_recorded_and_the_rest_goes_on(tmp_path):
    body, _, _ = RUNTIME_FAILURES["raises"]
    reference = _plugin(tmp_path, "class Broken(Controller):\n    name = 'broken'\n" + body)
    spec = parse_spec({"sweep": {"duration_s": 2.0}, "controllers": [{"name": reference}, {"name": "ndi-pi"}],
                       "points": {"names": ["cruise", "climb"]}}, text=reference)
    results = run_sweep(spec, tmp_path / "out", workers=1, quiet=True)
    statuses = results.groupby("controller")["status"].apply(set).to_dict()
    assert statuses == {reference: {"failed"}, "ndi-pi": {"ok"}}
    assert results.loc[results["controller"] == reference, "reason"].str.contains("sensor lost").all()


def test_the_example_s_own_test_passes():
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", str(EXAMPLE / "tests")], capture_output=True,
                          text=True, timeout=300, cwd=EXAMPLE,
                          env={**__import__("os").environ, "PYTHONPATH": f"{EXAMPLE}:{REPO}"})
    assert done.returncode == 0, done.stdout[-2000:]


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["native", "jsbsim"])
def test_the_example_is_graded_by_assess_beside_the_thesis_s_best(tmp_path, example_on_path, backend):
    out = tmp_path / backend
    assert main(["assess", "--backend", backend, "--controller", "lqr_pitch:LQRPitchRate", "--out", str(out),
                 "--quiet"]) == 0
    metrics = pd.read_csv(out / "metrics.csv")
    outside = metrics[metrics["series"].str.endswith("(outside)")]
    best = metrics[metrics["series"].str.startswith("adaptive P-SMC")]
    assert sorted(outside["point"]) == sorted(best["point"]) == ["approach", "climb", "cruise", "descent"]
    # every case ran its 30 s (at descent and approach the held step takes alpha past the model's 10 deg)
    assert outside["status"].isin(("ok", "outside-model")).all() and np.isfinite(outside["rise_time_s"]).all()
    assert "Outside controller lqr_pitch:LQRPitchRate" in (out / "report.md").read_text()


def test_assess_takes_an_outside_controller_by_any_path_and_gives_it_its_own_rows(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the path is not under the current folder
    out = tmp_path / "report"
    assert main(["assess", "--controller", EXAMPLE_FILE, "--out", str(out), "--quiet"]) == 0
    assert not [p.name for p in out.iterdir() if ":" in p.name]
    levels = pd.read_csv(out / "levels.csv", index_col=0)
    mine = levels.loc[EXAMPLE_FILE]  # a level at each point, or none where its equivalent system grades nothing
    assert EXAMPLE_FILE in levels.index and len(mine) == 4 and (mine.between(1, 4) | mine.isna()).all()
    verdicts = pd.read_csv(out / "verdicts.csv")  # its every spec on both sheets, and its margins on the hard specs
    own = verdicts[verdicts["controller"] == EXAMPLE_FILE]
    assert set(own["sheet"]) == {"handling", "thesis"} and set(own["point"]) == {"climb", "cruise", "descent", "approach"}
    hard = verdicts[(verdicts["controller"] == "LQRPitchRate (outside)") & (verdicts["class"] == "hard")]
    assert set(hard["spec"]) == {"gain_margin_upper", "gain_margin_lower", "delay_margin"} and len(hard) == 3 * 4
    card = pd.read_csv(out / "scorecard.csv")
    assert sorted(set(card["series"])) == ["LQRPitchRate (outside)", "do-smc-p"]
    margins = pd.read_csv(out / "margins.csv")  # its own margins, named as the scorecard names it
    assert list(margins["controller"].unique()) == ["LQRPitchRate (outside)"] and len(margins) == 4
    assert (margins["gain_margin_upper_db"] > 0).all() and (margins["delay_margin_s"] > 0).all()
    assert "Thesis Fig. -." not in (out / "report.md").read_text()


@pytest.mark.slow
def test_the_guide_s_own_example_runs_and_has_margins_at_cruise(tmp_path):
    """docs/plugins.md's five-minute plug-in, exactly as the page gives it, passes margins' stability test."""
    import json
    import re as regex

    code = regex.search(r"```python\n(.*?)```", (REPO / "docs" / "plugins.md").read_text(), regex.S).group(1)
    (tmp_path / "my_pitch.py").write_text("\n".join(line[3:] for line in code.split("\n")))
    done = subprocess.run([sys.executable, "-m", "harness", "margins", "--controller", "my_pitch.py:MyPitch", "--json",
                           "--out", "m"], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["gain_margin_db"]["upper"] > 6.0


def test_every_output_writes_a_margin_beyond_the_search_range_one_way():
    from harness.assess.margins import DELAY_RESOLUTION_S, margin_text

    assert margin_text(None, "lower") == "<-40" and margin_text(float("nan"), "upper") == ">+40"
    assert margin_text(None, "delay") == ">3" and margin_text(12.345, "upper") == "+12.3"
    assert margin_text(DELAY_RESOLUTION_S, "delay") == "<=0.024 (the resolution)"
    assert margin_text(0.43, "delay") == "0.43"
