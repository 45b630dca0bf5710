import control
import numpy as np
import pytest

from harness.flight_points import point_by_name
from harness.linear import lateral_modes, linearise, longitudinal_modes

# thesis (3.6): the FC8 model (M 0.7, 40,000 ft) with w-dot solved, states [u w q theta], input elevator
THESIS_3_6_A = np.array([
    [0.00187, 0.0263, -86.15, -31.939],
    [-0.07, -0.2941, 672.9, -4.12],
    [0.0002653, -0.0009834, -0.3449, 0.0003729],
    [0.0, 0.0, 1.0, 0.0],
])
THESIS_3_6_B = np.array([1.93, -15.21, -0.9686, 0.0])


@pytest.fixture(scope="module")
def fc8():
    return linearise(point_by_name("FC8"))


def test_fc8_modes_are_the_thesis_section_3_1_2_values(fc8):
    modes = longitudinal_modes(fc8[0])
    assert modes["short_period"]["zeta"] == pytest.approx(0.356, abs=0.001)
    assert modes["short_period"]["omega_rad_s"] == pytest.approx(0.88, abs=0.001)
    assert modes["phugoid"]["zeta"] == pytest.approx(0.0633, abs=0.0002)
    # thesis 0.0782: ours uses g = 32.05 ft/s^2 at 40,000 ft where the thesis used 32.2 (docs/model.md)
    assert modes["phugoid"]["omega_rad_s"] == pytest.approx(0.0782, rel=0.003)


def test_fc8_matrix_is_the_thesis_equation_3_6(fc8):
    a, b = fc8[0].a, fc8[0].b[:, 0]
    # entries without g: within the thesis's printed digits (V = 677.6 ft/s from the ISA vs 678)
    g_free = np.ones_like(a, dtype=bool)
    g_free[:, 3] = False  # the theta column carries g cos(theta0) and g sin(theta0)
    assert np.allclose(a[g_free], THESIS_3_6_A[g_free], rtol=1e-3, atol=2e-4)
    # g terms: thesis g = 32.2, ours g(40,000 ft) = 32.05 (0.47 % less)
    assert np.allclose(a[:3, 3], THESIS_3_6_A[:3, 3], rtol=0.006)
    assert np.allclose(b, THESIS_3_6_B, rtol=1e-3)


def test_export_as_python_control(fc8):
    sys = fc8[0].to_control()
    assert isinstance(sys, control.StateSpace)
    assert sys.nstates == 4 and sys.ninputs == 1
    assert np.allclose(np.sort_complex(control.poles(sys)), np.sort_complex(fc8[0].eigenvalues))
    lat = fc8[1].to_control()
    assert lat.nstates == 5 and lat.ninputs == 2


def test_lateral_modes_are_classified(fc8):
    modes = lateral_modes(fc8[1])
    assert 0 < modes["dutch_roll"]["zeta"] < 0.3 and 0.5 < modes["dutch_roll"]["omega_rad_s"] < 1.2
    assert modes["roll"]["eigenvalue_1_s"] < -0.2
    assert abs(modes["spiral"]["eigenvalue_1_s"]) < 0.05
    lateral_full = linearise(point_by_name("FC8"), "full")[1]
    assert abs(lateral_modes(lateral_full)["heading"]["eigenvalue_1_s"]) < 1e-9


@pytest.mark.parametrize("name", ["climb", "cruise", "descent", "approach", "FC1", "FC5", "FC10"])
def test_modes_exist_across_the_envelope(name):
    lon, lat = linearise(point_by_name(name))
    modes = longitudinal_modes(lon)
    assert modes["short_period"]["zeta"] > 0.2
    assert modes["short_period"]["omega_rad_s"] > 5 * modes["phugoid"]["omega_rad_s"]
    assert "dutch_roll" in lateral_modes(lat)


def test_numerical_linearisation_predicts_the_nonlinear_response():
    """A small doublet on the plant follows the linear model's prediction."""
    from controllers import make_controller
    from harness.plant.native import NativeBackend
    from harness.runner import simulate
    from harness.scenarios import scenario_by_name

    point = point_by_name("cruise")
    scenario = scenario_by_name("elevator-doublet", {"amplitude_deg": 0.1})
    data = simulate(NativeBackend(dt_s=0.005), make_controller("none"), scenario, [point], 10.0)[0].data
    lon = linearise(point)[0].to_control()
    response = control.forced_response(lon, T=data["time_s"].to_numpy(), U=data["elevator_rad"].to_numpy())
    q_linear = response.outputs[2]
    peak = np.max(np.abs(data["q_rad_s"]))
    assert np.max(np.abs(q_linear - data["q_rad_s"].to_numpy())) < 0.02 * peak


# The issue's tolerances on CR-2144's printed modes, relative (the spiral: 15 % or 0.002 1/s absolute)
_PRINTED_TOLERANCE = {"short_period_zeta": 0.02, "short_period_omega_rad_s": 0.02, "phugoid_zeta": 0.03,
                      "phugoid_omega_rad_s": 0.03, "dutch_roll_zeta": 0.05, "dutch_roll_omega_rad_s": 0.03,
                      "roll_inverse_time_constant_1_s": 0.05}


def _our_modes(condition: str, equations: str | None = None) -> dict[str, float]:
    lon, lat = linearise(point_by_name(condition)) if equations is None else linearise(point_by_name(condition),
                                                                                        equations)
    longitudinal, lateral = longitudinal_modes(lon), lateral_modes(lat)
    return {"short_period_zeta": longitudinal["short_period"]["zeta"],
            "short_period_omega_rad_s": longitudinal["short_period"]["omega_rad_s"],
            "phugoid_zeta": longitudinal["phugoid"]["zeta"],
            "phugoid_omega_rad_s": longitudinal["phugoid"]["omega_rad_s"],
            "dutch_roll_zeta": lateral["dutch_roll"]["zeta"],
            "dutch_roll_omega_rad_s": lateral["dutch_roll"]["omega_rad_s"],
            "roll_inverse_time_constant_1_s": -lateral["roll"]["eigenvalue_1_s"],
            # CR-2144 prints 1/T, positive for a stable spiral
            "spiral_inverse_time_constant_1_s": -lateral["spiral"]["eigenvalue_1_s"]}


def _printed():
    from harness.plant.aircraft_data import read_printed_modes

    table = read_printed_modes()
    return [(c, q, v) for c, row in table.iterrows() for q, v in row.items() if not np.isnan(v)]


@pytest.mark.parametrize(("condition", "quantity", "printed"), _printed())
def test_default_equations_give_cr2144s_printed_modes(condition, quantity, printed):
    ours = _our_modes(condition)[quantity]
    if quantity.startswith("spiral"):
        assert abs(ours - printed) <= max(0.15 * abs(printed), 0.002)
    else:
        assert ours == pytest.approx(printed, rel=_PRINTED_TOLERANCE[quantity])


def test_thesis_equations_move_the_lateral_modes_off_cr2144():
    """The g psi sin(theta0) side force and the small-angle kinematics of (6.22) as printed: the issue's
    measurements (FC1 Dutch roll damping +9 %, FC5 spiral root 0.0033 against CR-2144's 0.00903)."""
    assert _our_modes("FC1", "thesis")["dutch_roll_zeta"] == pytest.approx(0.0878 * 1.09, rel=0.01)
    assert _our_modes("FC5", "thesis")["spiral_inverse_time_constant_1_s"] == pytest.approx(0.00328, rel=0.02)


@pytest.mark.parametrize("condition", [f"FC{i}" for i in range(1, 11)])
def test_default_lateral_model_is_the_textbook_small_perturbation_model(condition):
    """At every CR-2144 condition the linearised default plant equals the body-axis small-perturbation
    lateral model written straight from Tables IX-3 and IX-8 (v-dot = Ybeta v / V + W0 p - U0 r +
    g cos(theta0) phi, primed moments, phi-dot = p + tan(theta0) r): the model CR-2144's factors come from."""
    from harness.plant.aircraft_data import load_conditions
    from harness.plant.atmosphere import gravity_fps2, isa

    row = load_conditions().loc[condition]
    tas = row["mach"] * float(isa(row["altitude_ft"]).speed_of_sound_fps)
    theta0 = row["alpha_trim_rad"]
    u0, w0, g = tas * np.cos(theta0), tas * np.sin(theta0), float(gravity_fps2(row["altitude_ft"]))
    a = np.array([
        [row["Ybeta"] / tas, w0, -u0, g * np.cos(theta0)],
        [row["Lbeta_p"] / tas, row["Lp_p"], row["Lr_p"], 0.0],
        [row["Nbeta_p"] / tas, row["Np_p"], row["Nr_p"], 0.0],
        [0.0, 1.0, np.tan(theta0), 0.0],
    ])
    textbook = np.sort_complex(np.linalg.eigvals(a))
    lateral = linearise(point_by_name(condition))[1]
    ours = np.linalg.eigvals(lateral.a)
    ours = np.sort_complex(np.delete(ours, np.argmin(np.abs(ours))))  # the heading root at zero
    assert np.allclose(ours, textbook, rtol=1e-5, atol=1e-7)
