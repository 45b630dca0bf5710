import numpy as np
import pytest

from harness.flight_points import point_by_name

THESIS_POINT_NAMES = ("climb", "cruise", "descent", "approach")


@pytest.fixture
def thesis_points():
    return [point_by_name(name) for name in THESIS_POINT_NAMES]


def zeros(n):
    return np.zeros(n)
