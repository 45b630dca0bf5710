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


@pytest.mark.jsbsim
@pytest.mark.parametrize("name", ["climb", "cruise", "descent", "approach"])
def test_jsbsim_linearisation_gives_the_native_plants_modes(name):
    """Two implementations of one model: JSBSim's accelerations from the aircraft file (its own gravity, round
    Earth, Mwdot lagged a frame and settled) against the native equations. Measured agreement 4e-4 relative
    or better; the bound leaves room for JSBSim's Earth model, not for a wrong sign or row."""
    from harness.jsbsim.linear import linearise_jsbsim
    from harness.linear import lateral_modes, longitudinal_modes

    point = point_by_name(name)
    (jsbsim_lon, jsbsim_lat), (native_lon, native_lat) = linearise_jsbsim(point), linearise(point)
    for native, jsbsim, modes in ((native_lon, jsbsim_lon, longitudinal_modes), (native_lat, jsbsim_lat, lateral_modes)):
        ours, theirs = modes(native), modes(jsbsim)
        for mode in set(ours) - {"heading"}:  # the heading root is zero in both, to rounding
            for key, value in ours[mode].items():
                assert theirs[mode][key] == pytest.approx(value, rel=1e-3), (name, mode, key)
    assert np.allclose(jsbsim_lon.b, native_lon.b, rtol=1e-3) and np.allclose(jsbsim_lat.b, native_lat.b, rtol=1e-3,
                                                                              atol=1e-6)


@pytest.mark.jsbsim
def test_linear_on_jsbsim_exports_and_refuses_native_only_options(capsys, tmp_path):
    code, out, _ = _run(capsys, "linear", "--point", "cruise", "--backend", "jsbsim", "--out", str(tmp_path), "--json")
    report = json.loads(out)
    assert code == 0 and report["backend"] == "jsbsim" and report["equations"] is None and len(report["files"]) == 8
    a = pd.read_csv(tmp_path / "longitudinal_A.csv", index_col="row").to_numpy()
    assert np.allclose(a, report["models"]["longitudinal"]["A"])
    code, _, err = _run(capsys, "linear", "--point", "cruise", "--backend", "jsbsim", "--equations", "thesis")
    assert code == 2 and "--equations applies to the native backend" in err and "Traceback" not in err
    code, _, err = _run(capsys, "linear", "--point", "cruise", "--backend", "fortran")
    assert code == 2 and "Backend 'fortran' is not available; accepted: native, jsbsim." in err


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
