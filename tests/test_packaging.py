"""The aircraft data must be found from an installed wheel, not only from the checkout."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_carries_the_aircraft_data_and_runs_from_it(tmp_path):
    wheels = tmp_path / "wheels"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels), str(REPO)],
        capture_output=True, text=True, timeout=300,
    )
    assert build.returncode == 0, build.stderr
    (wheel,) = wheels.glob("b747_harness-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for data_file in ("derivatives.csv", "flight_conditions.csv", "actuators.csv", "rudder_limit_schedule.csv",
                      "PROVENANCE.md"):
        assert f"harness/aircraft/b747/{data_file}" in names
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}
    probe = subprocess.run(
        [sys.executable, "-c", "import harness.plant.aircraft_data as a; print(a.aircraft_dir()); "
                               "print(a.load_conditions().loc['FC8', 'Mq'])"],
        cwd=elsewhere, env=env, capture_output=True, text=True, timeout=120,
    )
    assert probe.returncode == 0, probe.stderr
    directory, mq = probe.stdout.split()
    assert Path(directory) == site / "harness" / "aircraft" / "b747"
    assert float(mq) == -0.284
    run = subprocess.run([sys.executable, "-m", "harness", "run", "--duration-s", "1", "--no-plot", "--out", "out"],
                         cwd=elsewhere, env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
