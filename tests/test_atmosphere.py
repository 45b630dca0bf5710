import numpy as np
import pytest

from harness.plant.aircraft_data import aircraft_dir
from harness.plant.atmosphere import calibrated_airspeed_kts, gravity_fps2, isa
from harness.units import FT_PER_M, KG_M3_PER_SLUG_FT3, PA_PER_PSF
import pandas as pd


def _si(altitude_m):
    air = isa(altitude_m * FT_PER_M)
    return float(air.temperature_K), float(air.pressure_psf * PA_PER_PSF), float(air.density_slug_ft3 * KG_M3_PER_SLUG_FT3)


@pytest.mark.parametrize(
    "geometric_m, temperature_K, pressure_Pa, density_kg_m3",
    [
        # U.S. Standard Atmosphere 1976 (NOAA/NASA/USAF), Table I, geometric altitudes
        (0.0, 288.150, 101325.0, 1.2250),
        (5000.0, 255.676, 54048.0, 0.73643),
        (11000.0, 216.774, 22699.9, 0.36480),
        (20000.0, 216.650, 5529.3, 0.088910),
        (30000.0, 226.509, 1197.0, 0.018410),
    ],
)
def test_isa_1976_table(geometric_m, temperature_K, pressure_Pa, density_kg_m3):
    t, p, rho = _si(geometric_m)
    assert t == pytest.approx(temperature_K, abs=0.002)
    assert p == pytest.approx(pressure_Pa, rel=2e-4)
    assert rho == pytest.approx(density_kg_m3, rel=2e-4)


def test_speed_of_sound_sea_level_and_stratosphere():
    assert float(isa(0.0).speed_of_sound_fps) == pytest.approx(340.294 * FT_PER_M, rel=1e-5)
    assert float(isa(65000.0).speed_of_sound_fps) == pytest.approx(295.07 * FT_PER_M, rel=1e-4)


def test_cr2144_conditions_agree_with_isa():
    # PROVENANCE.md: dynamic pressure and airspeed agree with the ISA within 0.9 % at every condition
    frame = pd.read_csv(aircraft_dir() / "flight_conditions.csv", comment="#")
    for _, row in frame.iterrows():
        air = isa(row["altitude_ft"])
        tas = row["mach"] * float(air.speed_of_sound_fps)
        qbar = 0.5 * float(air.density_slug_ft3) * tas**2
        assert tas == pytest.approx(row["tas_fps"], rel=0.009), row["id"]
        assert qbar == pytest.approx(row["q_psf"], rel=0.009), row["id"]


def test_calibrated_airspeed_matches_cr2144_where_printed():
    frame = pd.read_csv(aircraft_dir() / "flight_conditions.csv", comment="#").dropna(subset=["vcas_kcas"])
    for _, row in frame.iterrows():
        vc = calibrated_airspeed_kts(row["mach"], isa(row["altitude_ft"]).pressure_psf)
        assert float(vc) == pytest.approx(row["vcas_kcas"], rel=0.01), row["id"]


def test_gravity():
    assert float(gravity_fps2(0.0)) == pytest.approx(32.174, abs=1e-3)
    assert 32.0 < float(gravity_fps2(40000.0)) < 32.1


def test_vectorised():
    air = isa(np.array([0.0, 36000.0, 65000.0]))
    assert air.temperature_K.shape == (3,)
    assert np.all(np.diff(air.pressure_psf) < 0)


def test_the_compiled_plant_s_atmosphere_is_this_module_s():
    """harness.plant.kernels works the air data out in scalar code of its own (numba's cache is per file): the same
    temperature, pressure, speed of sound, calibrated airspeed and gravity as this module, to rounding, through
    the troposphere, the tropopause and above."""
    from harness.plant import atmosphere, kernels

    for altitude_ft in (0.0, 1500.0, 20000.0, 36089.0, 40000.0, 65000.0, 90000.0):
        layer, dh, temperature = kernels.atmosphere_layer(altitude_ft)
        expected_t, expected_p = atmosphere.temperature_pressure(altitude_ft)
        assert temperature == pytest.approx(float(expected_t), rel=1e-13)
        assert kernels.pressure_psf(layer, dh, temperature) == pytest.approx(float(expected_p), rel=1e-12)
        assert kernels.speed_of_sound_fps(temperature) == pytest.approx(
            float(atmosphere.speed_of_sound_fps(expected_t)), rel=1e-13)
        assert kernels.gravity_fps2(altitude_ft) == pytest.approx(float(gravity_fps2(altitude_ft)), rel=1e-13)
        for mach in (0.2, 0.65, 0.9):
            assert kernels.calibrated_airspeed_kts(mach, float(expected_p)) == pytest.approx(
                float(calibrated_airspeed_kts(mach, expected_p)), rel=1e-12)
