import shutil

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import RegularGridInterpolator

from harness.plant.aircraft_data import (
    TABLE_QUANTITIES,
    aircraft_dir,
    build_schedule,
    default_schedule,
    load_conditions,
)
from harness.errors import HarnessError


def test_ten_conditions_are_table_nodes_reproduced_exactly():
    conditions = load_conditions()
    schedule = default_schedule()
    assert list(conditions.index) == [f"FC{i}" for i in range(1, 11)]
    for name, row in conditions.iterrows():
        looked_up = schedule.lookup(row["mach"], row["altitude_ft"])[:, 0]
        expected = row[list(TABLE_QUANTITIES)].to_numpy(dtype=float)
        assert np.array_equal(looked_up, expected), name


def test_values_are_the_csv_values():
    raw = pd.read_csv(aircraft_dir() / "derivatives.csv", comment="#").set_index("id")
    conditions = load_conditions()
    assert conditions.loc["FC8", "Mq"] == raw.loc["CR2144_FC8", "Mq"] == -0.284
    assert conditions.loc["FC8", "Xu"] == 0.00187  # PROVENANCE.md: the settled sign
    # Ydr is Y*dr times the condition's true airspeed; Yda is 0 where the source leaves it blank
    assert conditions.loc["FC9", "Ydr"] == pytest.approx(0.00729 * 774)
    assert conditions.loc["FC8", "Yda"] == 0.0


def test_breakpoints_are_the_union_of_the_conditions():
    schedule = default_schedule()
    assert schedule.mach.tolist() == [0.198, 0.249, 0.45, 0.5, 0.65, 0.7, 0.8, 0.9]
    assert schedule.altitude_ft.tolist() == [0.0, 20000.0, 40000.0]


def test_each_altitude_row_is_linear_in_mach_and_clamped():
    schedule = default_schedule()
    c = load_conditions()
    k = schedule.index("Mq")
    # 20,000 ft row: FC5 (0.5), FC6 (0.65), FC7 (0.8); below 0.5 clamped to FC5, above 0.8 to FC7
    row = schedule.values[:, 1, k]
    assert row[schedule.mach.tolist().index(0.198)] == c.loc["FC5", "Mq"]
    assert row[schedule.mach.tolist().index(0.9)] == c.loc["FC7", "Mq"]
    assert row[schedule.mach.tolist().index(0.7)] == pytest.approx(
        c.loc["FC6", "Mq"] + (0.7 - 0.65) / 0.15 * (c.loc["FC7", "Mq"] - c.loc["FC6", "Mq"]))
    # 40,000 ft row below FC8's Mach 0.7 is FC8
    assert schedule.values[0, 2, k] == c.loc["FC8", "Mq"]


def test_approach_blends_flapped_fc2_with_clean_fc5():
    c = load_conditions()
    value = default_schedule().lookup_named(0.25, 8000.0)["Mde"]
    row0 = c.loc["FC2", "Mde"] + (0.25 - 0.249) / (0.45 - 0.249) * (c.loc["FC3", "Mde"] - c.loc["FC2", "Mde"])
    row20k = c.loc["FC5", "Mde"]  # clamped: FC5 is the lowest Mach at 20,000 ft
    assert value == pytest.approx(0.6 * row0 + 0.4 * row20k, rel=1e-12)


def test_lookup_clamps_outside_the_table():
    schedule = default_schedule()
    inside = schedule.lookup(0.9, 40000.0)
    assert np.array_equal(schedule.lookup(1.2, 55000.0), inside)
    assert np.array_equal(schedule.lookup(0.1, -500.0), schedule.lookup(0.198, 0.0))


@settings(max_examples=200, deadline=None)
@given(st.floats(0.198, 0.9), st.floats(0.0, 40000.0))
def test_lookup_is_bilinear_like_an_independent_interpolator(mach, altitude_ft):
    schedule = default_schedule()
    reference = RegularGridInterpolator((schedule.mach, schedule.altitude_ft), schedule.values, method="linear")
    assert np.allclose(schedule.lookup(mach, altitude_ft)[:, 0], reference([[mach, altitude_ft]])[0],
                       rtol=1e-12, atol=1e-15)


def test_batch_lookup_equals_single_lookups():
    schedule = default_schedule()
    mach = np.array([0.25, 0.5, 0.76, 0.85])
    altitude = np.array([8000.0, 20000.0, 25000.0, 36000.0])
    batch = schedule.lookup(mach, altitude)
    for i in range(4):
        assert np.allclose(batch[:, i], schedule.lookup(mach[i], altitude[i])[:, 0], rtol=1e-14)


@pytest.fixture
def data_copy(tmp_path):
    target = tmp_path / "b747"
    shutil.copytree(aircraft_dir(), target)
    return target


def test_missing_column_is_named(data_copy):
    path = data_copy / "derivatives.csv"
    text = path.read_text().replace(",Mde,", ",Mde_renamed,")
    path.write_text(text)
    with pytest.raises(HarnessError, match=r"derivatives.csv has no column 'Mde'"):
        load_conditions(data_copy)


def _set_cell(path, row_id, column, text):
    frame = pd.read_csv(path, comment="#", dtype=str, keep_default_na=False)
    frame.loc[frame["id"] == row_id, column] = text
    path.write_text("# comment\n" + frame.to_csv(index=False))


@pytest.mark.parametrize("file_name, row_id, column, text, message", [
    ("derivatives.csv", "CR2144_FC6", "Mq", "-0.5x35",
     r"derivatives.csv, column 'Mq', row 'CR2144_FC6': '-0.5x35' is not a finite number"),
    ("flight_conditions.csv", "CR2144_FC3", "alpha_trim_deg", "",
     r"flight_conditions.csv, column 'alpha_trim_deg', row 'CR2144_FC3': '' is not a finite number"),
])
def test_bad_cell_names_file_column_and_row(data_copy, file_name, row_id, column, text, message):
    _set_cell(data_copy / file_name, row_id, column, text)
    with pytest.raises(HarnessError, match=message):
        load_conditions(data_copy)


def test_schedule_from_other_conditions_keeps_the_rule():
    c = load_conditions()
    shifted = c.copy()
    shifted["Mq"] = shifted["Mq"] * 2
    schedule = build_schedule(shifted)
    assert schedule.lookup_named(0.7, 40000.0)["Mq"] == 2 * c.loc["FC8", "Mq"]
