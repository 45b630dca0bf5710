import pytest

from harness.flight_points import THESIS_POINTS, point_by_name

THESIS_POINT_NAMES = tuple(THESIS_POINTS)


@pytest.fixture
def thesis_points():
    return [point_by_name(name) for name in THESIS_POINT_NAMES]

