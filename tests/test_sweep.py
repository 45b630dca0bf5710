"""Sweeps: the spec, the executors agreeing, the store surviving interruption, corruption and lost workers."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import controllers
from controllers.open_loop import OpenLoop
from harness.cli import main
from harness.errors import HarnessError
from harness.metrics import METRIC_KEYS
from harness.sweep.run import WORKER_LOST, run_sweep, run_unit, work_units
from harness.sweep.spec import load_spec, parse_spec

REPO = Path(__file__).resolve().parents[1]
SPEC = """
[sweep]
name = "test"
seed = 11
duration_s = 3.0
scenarios = ["q-step"]
batch_size = 4

[[controllers]]
name = "do-smc-p"
[controllers.grid]
kp = [1.0, 1.5]

[points]
names = ["cruise"]
mach = [0.5, 0.8]
altitude_ft = [10000, 30000]

[uncertainty]
samples = 2
method = "lhs"
derivatives = { Mde = 0.2, Mq = 0.2 }
sensor_noise = { q_rad_s = 1e-4 }
"""


def write_spec(tmp_path, text=SPEC, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_spec_expands_into_reproducible_cases(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    cases = list(spec.cases())
    assert spec.n_cases == len(cases) == 2 * 5 * 2
    assert len({c.key() for c in cases}) == len(cases)
    scales = {c.sample: dict(c.scales) for c in cases}
    assert all(0.8 <= v <= 1.2 for s in scales.values() for v in s.values())
    # Latin hypercube: the two samples fall in different halves of each range
    for name in ("Mde", "Mq"):
        assert sorted(s[name] > 1.0 for s in scales.values()) == [False, True]
    assert load_spec(write_spec(tmp_path)).scales(1) == spec.scales(1)  # from the seed alone
    # a case re-run alone gives the numbers it gives in its batch
    (unit_key, unit), *_ = list(work_units(spec))
    together, _ = run_unit(unit)
    alone, _ = run_unit(unit[2:3])
    assert alone[0]["key"] == together[2]["key"]
    assert alone[0]["rise_time_s"] == pytest.approx(together[2]["rise_time_s"], rel=1e-12)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('seed = 11', 'seed = 11\nsede = 3'), "Unknown key 'sede' in [sweep]"),
    (lambda t: t + "\n[plots]\nx = 1\n", "Unknown section '[plots]'"),
    (lambda t: t.replace("mach = [0.5, 0.8]", "mach = [0.5, 0.95]"), "points.mach holds 0.95, outside the data envelope"),
    (lambda t: t.replace("kp = [1.0, 1.5]", "kp = []"), "'controllers.grid.kp' is empty"),
    (lambda t: t.replace('method = "lhs"', 'method = "sobol"'), "uncertainty.method = 'sobol' is not accepted"),
    (lambda t: t.replace("Mde = 0.2", "Mdx = 0.2"), "names 'Mdx', which is not a derivative"),
    (lambda t: t.replace("kp = [1.0, 1.5]", "kp = [-1.0]"), "must be positive"),
    (lambda t: t.replace('scenarios = ["q-step"]', 'scenarios = []'), "'sweep.scenarios' is empty"),
])
def test_malformed_specs_are_refused_naming_the_key(tmp_path, capsys, edit, message):
    path = write_spec(tmp_path, edit(SPEC))
    with pytest.raises(HarnessError, match=message.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")):
        load_spec(path)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("b747-harness: error:")


def test_an_enormous_product_is_streamed():
    spec = parse_spec({"sweep": {"batch_size": 100},
                       "points": {"mach": list(np.linspace(0.2, 0.9, 100)), "altitude_ft": list(np.linspace(0, 40000, 100))},
                       "uncertainty": {"samples": 100_000, "derivatives": {"Mq": 0.1}}})
    assert spec.n_cases == 1_000_000_000  # counted, not built: the first unit comes without the rest
    _, first = next(iter(work_units(spec)))
    assert len(first) == 100


@pytest.mark.slow
def test_serial_pool_and_dask_give_identical_metrics(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    frames = {}
    for label, workers, scheduler in (("serial", 1, None), ("pool", 2, None), ("dask", 2, "local")):
        results = run_sweep(spec, tmp_path / label, workers, scheduler, quiet=True)
        frames[label] = results.sort_values("key").reset_index(drop=True)
    columns = ["key", "status", "rise_time_s", "overshoot_pct", "steady_state_error_pct", "settling_time_5pct_s"]
    assert (frames["serial"]["status"] == "ok").all() and len(frames["serial"]) == 20
    assert frames["serial"][columns].equals(frames["pool"][columns])
    assert frames["serial"][columns].equals(frames["dask"][columns])


def test_corrupt_store_file_is_detected_and_recomputed(tmp_path, capsys):
    path = write_spec(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    parts = sorted((out / "parts").glob("*.parquet"))
    victim = parts[1]
    victim.write_bytes(victim.read_bytes()[:100])
    capsys.readouterr()
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    assert f"corrupt store file {victim.name}" in capsys.readouterr().err
    results = pd.read_parquet(out / "results.parquet")
    assert len(results) == 20 and results["key"].is_unique


@pytest.mark.slow
def test_sigint_then_resume_runs_each_case_exactly_once(tmp_path):
    spec_text = SPEC.replace("batch_size = 4", "batch_size = 1").replace("duration_s = 3.0", "duration_s = 8.0")
    path = write_spec(tmp_path, spec_text)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "harness", "sweep", str(path), "--out", str(out), "--workers", "1", "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    process = subprocess.Popen(command, cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "parts").glob("*.parquet"))) < 3:
        time.sleep(0.1)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    first = {p.name: p.stat().st_mtime_ns for p in (out / "parts").glob("*.parquet")}
    assert 3 <= len(first) < 20
    done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    results = pd.read_parquet(out / "results.parquet")
    assert len(results) == 20 and results["key"].is_unique
    for name, mtime in first.items():  # no completed case run again
        assert (out / "parts" / name).stat().st_mtime_ns == mtime


class _KillOnce(OpenLoop):
    """Kills its worker process the first time it runs anywhere (a marker file remembers)."""

    name = "kill-once"
    marker: Path

    def update(self, t_s, state, command):
        if not self.marker.exists():
            self.marker.write_text("killed")
            os._exit(1)
        return super().update(t_s, state, command)


class _KillAlways(OpenLoop):
    name = "kill-always"

    def update(self, t_s, state, command):
        os._exit(1)


@pytest.fixture
def killers(tmp_path):
    _KillOnce.marker = tmp_path / "killed-once"
    controllers.BUILTIN_CONTROLLERS.update({"kill-once": _KillOnce, "kill-always": _KillAlways})
    yield
    for name in ("kill-once", "kill-always"):
        controllers.BUILTIN_CONTROLLERS.pop(name)


def test_a_killed_worker_is_retried_once_then_its_cases_fail(tmp_path, killers):
    text = SPEC.replace('name = "do-smc-p"\n[controllers.grid]\nkp = [1.0, 1.5]',
                        'name = "kill-once"\n\n[[controllers]]\nname = "kill-always"\n\n[[controllers]]\nname = "none"')
    text = text.replace('sensor_noise = { q_rad_s = 1e-4 }', '')
    spec = load_spec(write_spec(tmp_path, text))
    results = run_sweep(spec, tmp_path / "out", workers=2, quiet=True)
    assert len(results) == spec.n_cases == 30 and results["key"].is_unique
    by_controller = results.groupby("controller")["status"]
    assert set(by_controller.get_group("kill-once")) == {"ok"}  # lost once, retried, done
    assert set(by_controller.get_group("none")) == {"ok"}
    lost = results[results["controller"] == "kill-always"]
    assert set(lost["status"]) == {"failed"}
    assert set(lost["reason"]) == {f"{WORKER_LOST}: its process exited with status 1"}


def test_a_raising_controller_fails_its_cases_and_the_sweep_goes_on(tmp_path):
    text = SPEC.replace("kp = [1.0, 1.5]", "kp = [1.0]").replace('name = "test"', 'name = "raise"')
    spec = load_spec(write_spec(tmp_path, text))
    (unit_key, cases), *_ = list(work_units(spec))
    records, _ = run_unit([cases[0].__class__(**{**cases[0].__dict__, "scenario": "q-step", "dt_s": 0.5})])
    assert records[0]["status"] == "failed" and "Step 0.5 s is not accepted" in records[0]["reason"]


def test_histories_are_stored_when_asked(tmp_path):
    text = SPEC.replace("[uncertainty]", "[output]\nhistories = true\nlevels = true\n\n[uncertainty]")
    # long enough for the equivalent system's 10 s fit window (the handling sheet's loes_fit_window_s)
    spec = load_spec(write_spec(tmp_path, text.replace("duration_s = 3.0", "duration_s = 11.5")))
    results = run_sweep(spec, tmp_path / "out", workers=1, quiet=True)
    histories = pd.concat([pd.read_parquet(p) for p in (tmp_path / "out" / "histories").glob("*.parquet")])
    assert set(histories["key"]) == set(results["key"])
    assert {"time_s", "q_rad_s", "elevator_rad", "theta_rad"} <= set(histories.columns)
    # a level wherever the equivalent system grades (harness.specs.grade), none with the reason where it does not
    levels, notes = results["short_period_level"], results["short_period_note"].fillna("")
    assert (levels.between(1, 4) | levels.isna()).all() and levels.notna().any()
    assert (notes[levels.isna()] != "").all()
    assert notes[levels.notna() & (notes != "")].str.contains("not graded").all()  # a spec of the level not graded


def test_a_gain_grid_runs_in_one_unit_with_the_numbers_of_each_value_alone():
    spec = parse_spec({"sweep": {"name": "grid", "duration_s": 8.0, "scenarios": ["q-step"]},
                       "controllers": [{"name": "do-smc-p", "grid": {"kp": [0.5, 1.5, 3.0], "k": [0.005, 0.02]}},
                                       {"name": "ndi-pi", "grid": {"design_point": ["cruise", "climb"]}}],
                       "points": {"names": ["climb", "approach"]}}, text="grid")
    units = list(work_units(spec))
    assert [len(cases) for _, cases in units] == [12, 4]  # each controller's grid x points: one unit
    for _, cases in units:
        together, _ = run_unit(cases)
        for case, record in zip(cases, together):
            (alone,) = run_unit([case])[0]
            assert record["status"] == alone["status"] == "ok"
            assert {k: record[k] for k in METRIC_KEYS} == {k: alone[k] for k in METRIC_KEYS}


def test_sweep_summaries_give_percentiles_worst_cases_and_readable_maps(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(write_spec(tmp_path)), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    results = pd.read_parquet(out / "results.parquet")
    summary = pd.read_csv(out / "summary.csv")
    for _, row in summary.iterrows():
        cases = results[(results["params"] == row["params"])]
        for q in (5, 95):  # numpy's percentiles of the cases, computed here independently
            assert row[f"p{q}_overshoot_pct"] == pytest.approx(np.nanpercentile(cases["overshoot_pct"], q))
        assert row["median_overshoot_pct"] == pytest.approx(np.nanmedian(cases["overshoot_pct"]))
        ends = ["ok", "failed", "diverged", "outside_model", "nonfinite_command"]
        assert row[ends].sum() == row["cases"] == len(cases)  # every case counted once, whatever its end
        assert row["outside_model"] == (cases["status"] == "outside-model").sum()
    worst = pd.read_csv(out / "worst_cases.csv")
    assert len(worst) == 2 * 5  # two gains x five points
    for _, row in worst.iterrows():
        cases = results[(results["params"] == row["params"]) & (results["point"] == row["point"])]
        assert row["worst_overshoot_pct"] == pytest.approx(cases["overshoot_pct"].max())
        assert cases.set_index("key").loc[row["worst_overshoot_pct_case"], "overshoot_pct"] == pytest.approx(
            row["worst_overshoot_pct"], rel=1e-11)  # the CSV holds 12 significant figures
    maps = sorted(p.name for p in out.glob("map_*.png"))
    assert maps == ["map_do-smc-p_kp-1.0.png", "map_do-smc-p_kp-1.5.png"]


def test_every_case_of_the_summary_is_counted_once_whatever_its_end():
    """A NaN plug-in's cases (nonfinite-command) used to count as none of ok, failed or diverged."""
    from harness.sweep.summary import summary_table

    statuses = ["ok", "nonfinite-command", "nonfinite-command", "failed", "outside-model", "diverged"]
    results = pd.DataFrame({"backend": "native", "controller": "p", "params": "{}", "scenario": "q-step",
                            "key": [str(i) for i in range(6)], "status": statuses,
                            **{c: np.nan for c in ("rise_time_s", "overshoot_pct", "settling_time_5pct_s",
                                                   "steady_state_error_pct")}})
    (row,) = summary_table(results).to_dict("records")
    assert (row["cases"], row["ok"], row["nonfinite_command"], row["failed"], row["outside_model"], row["diverged"]) == (
        6, 1, 2, 1, 1, 1)
