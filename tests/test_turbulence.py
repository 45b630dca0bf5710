import numpy as np
import pytest

from controllers import make_controller
from harness.errors import HarnessError
from harness.flight_points import point_by_name
from harness.jsbsim.backend import JSBSimBackend
from harness.plant.native import NativeBackend
from harness.runner import simulate
from harness.scenarios import scenario_by_name
from harness.plant.turbulence import DrydenTurbulence, scales


def test_dryden_scales_of_mil_f_8785c():
    lengths, sigmas = scales(35000.0)
    assert lengths.tolist() == [1750.0] * 3 and sigmas.tolist() == pytest.approx([5.0] * 3)  # Figure 7
    lengths, sigmas = scales(500.0)  # low altitude: L_w = h, sigma_w = 0.1 u20 (30 kt)
    assert lengths[2] == 500.0 and sigmas[2] == pytest.approx(0.1 * 50.63, rel=1e-3)
    assert lengths[0] == pytest.approx(500.0 / (0.177 + 0.000823 * 500.0) ** 1.2)
    middle = scales(1500.0)[1]
    assert scales(1000.0)[1][2] < middle[2] < scales(2000.0)[1][2] or scales(1000.0)[1][2] > middle[2] > scales(2000.0)[1][2]


def test_gust_intensities_and_seeding():
    turbulence = DrydenTurbulence(seed=3)
    turbulence.reset([25000.0], [760.0], 0.01)
    gusts = np.array([turbulence.step() for _ in range(100_000)])[:, :, 0]
    assert gusts.std(axis=0) == pytest.approx([6.6] * 3, rel=0.1)  # sigma at 25,000 ft
    again = DrydenTurbulence(seed=3)
    again.reset([25000.0], [760.0], 0.01)
    assert np.array_equal(np.array([again.step() for _ in range(100)])[:, :, 0], gusts[:100])
    with pytest.raises(HarnessError, match="accepted: moderate"):
        DrydenTurbulence("severe")


def test_turbulence_moves_the_native_plant_and_a_case_ignores_its_batch():
    points = [point_by_name("cruise"), point_by_name("climb")]
    scenario = scenario_by_name("trim-hold")
    batch = simulate(NativeBackend(turbulence=DrydenTurbulence(seed=7)), make_controller("none"), scenario, points, 20.0)
    single = simulate(NativeBackend(turbulence=DrydenTurbulence(seed=7)), make_controller("none"), scenario, points[:1],
                      20.0)[0]
    assert np.allclose(batch[0].data["q_rad_s"], single.data["q_rad_s"], rtol=1e-12, atol=1e-15)
    d = batch[0].data
    assert d["w_gust_fps"].std() > 1.0 and np.abs(d["q_rad_s"]).max() > 1e-4
    assert d["alpha_rad"].std() > 1e-3  # alpha is relative to the air
    assert batch[0].metadata["backend"]["turbulence"] == "moderate"


@pytest.mark.jsbsim
def test_jsbsim_turbulence_is_seeded():
    point = [point_by_name("cruise")]
    scenario = scenario_by_name("trim-hold")
    first = simulate(JSBSimBackend(turbulence_seed=5), make_controller("none"), scenario, point, 10.0)[0].data
    again = simulate(JSBSimBackend(turbulence_seed=5), make_controller("none"), scenario, point, 10.0)[0].data
    other = simulate(JSBSimBackend(turbulence_seed=6), make_controller("none"), scenario, point, 10.0)[0].data
    assert np.array_equal(first["q_rad_s"], again["q_rad_s"])
    assert not np.array_equal(first["q_rad_s"], other["q_rad_s"])
    assert first["w_gust_fps"].std() > 0.5
