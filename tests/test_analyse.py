"""trim, plot and the linear models' export."""

import json

import numpy as np
import pandas as pd
import pytest
import scipy.io

from harness.cli import main
from harness.flight_points import point_by_name, reference_condition
from harness.linear import linearise


def _run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("backend", ["native", pytest.param("jsbsim", marks=pytest.mark.jsbsim)])
def test_trim_gives_the_reference_condition_and_zero_accelerations(capsys, backend):
    code, out, _ = _run(capsys, "trim", "--point", "FC8", "--backend", backend, "--json")
    report = json.loads(out)
    ref = reference_condition(point_by_name("FC8"))
    assert code == 0 and report["reference"]["u0_fps"] == pytest.approx(ref.u_fps)
    assert report["reference"]["weight_lb"] == pytest.approx(636636.0, rel=1e-4)  # CR-2144 Table IX-3
    assert report["derivatives"]["Mq"] == -0.284  # CR-2144 at FC8, a table node (aircraft/b747/derivatives.csv)
    assert all(abs(v) < 1e-9 for v in report["accelerations"].values()), report["accelerations"]


def test_linear_exports_a_b_c_d_that_python_control_reads_back(capsys, tmp_path):
    import control

    code, out, _ = _run(capsys, "linear", "--point", "cruise", "--out", str(tmp_path / "csv"), "--json")
    report = json.loads(out)
    longitudinal, lateral = linearise(point_by_name("cruise"))
    assert code == 0 and len(report["files"]) == 8
    a = pd.read_csv(tmp_path / "csv" / "longitudinal_A.csv", index_col="row")
    assert list(a.columns) == list(longitudinal.states) and np.array_equal(a.to_numpy(), longitudinal.a)
    _run(capsys, "linear", "--point", "cruise", "--out", str(tmp_path / "mat"), "--format", "mat")
    mat = scipy.io.loadmat(tmp_path / "mat" / "linear_models.mat")
    system = control.ss(mat["lateral_A"], mat["lateral_B"], mat["lateral_C"], mat["lateral_D"])
    assert np.allclose(sorted(system.poles(), key=lambda z: (z.real, z.imag)),
                       sorted(np.linalg.eigvals(lateral.a), key=lambda z: (z.real, z.imag)))


def test_plot_overlays_runs_and_refuses_a_missing_signal(capsys, tmp_path):
    for controller in ("do-smc-p", "smc-sat"):
        assert _run(capsys, "run", "--controller", controller, "--duration-s", "4", "--no-plot",
                    "--out", str(tmp_path))[0] == 0
    runs = sorted(str(p) for p in tmp_path.glob("*.csv"))
    out = tmp_path / "overlay.png"
    code, _, _ = _run(capsys, "plot", *runs, "--signals", "q_rad_s,elevator_rad,alpha_rad", "--out", str(out))
    assert code == 0 and out.stat().st_size > 20_000
    code, _, err = _run(capsys, "plot", *runs, "--signals", "q_deg_s")
    assert code == 2 and "Signal 'q_deg_s' is not in" in err and "Traceback" not in err
    code, _, err = _run(capsys, "plot", str(tmp_path / "nope.csv"))
    assert code == 2 and "does not exist" in err
