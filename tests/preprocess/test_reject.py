"""Pre-processing keeps the reason of every rejection."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import ParameterError
from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import Observations
from harstream.preprocess.reject import preprocess


def test_each_reason():
    data = np.zeros((10, 10), dtype=np.int8)
    data[5, 5] = 100
    data[0, 0] = -1
    grid = OccupancyMap(data, resolution=1.0)
    xy = np.array(
        [[2.5, 2.5], [np.nan, 1.0], [9.5, 9.5], [5.5, 5.5], [0.5, 0.5], [20.0, 1.0], [3.0, 3.0]]
    )
    robot = np.array(
        [[2.0, 2.0], [0, 0], [2.0, 2.0], [5.0, 5.0], [0, 0], [19.0, 1.0], [np.nan, np.nan]]
    )
    obs = Observations.create(np.arange(7), xy, robot_xy=robot)
    status = preprocess(obs, max_range=5.0, occupancy=grid)
    assert status.tolist() == [
        "kept",
        "non_finite",
        "out_of_range",
        "occupied",
        "outside_map",
        "outside_map",
        "kept",
    ]


def test_limits_can_be_switched_off():
    obs = Observations.create([0], [[100.0, 0.0]], robot_xy=[[0.0, 0.0]])
    assert preprocess(obs, max_range=None).tolist() == ["kept"]
    assert preprocess(obs).tolist() == ["out_of_range"]


@pytest.mark.parametrize("bad", [0.0, -1.0, float("inf")])
def test_bad_range(bad):
    with pytest.raises(ParameterError, match="max_range"):
        preprocess(Observations.empty(), max_range=bad)


def test_the_range_and_the_occupied_threshold_are_inclusive_limits():
    """Exactly max_range from the robot is kept (farther is out of range); a cell exactly at
    the map's occupied threshold is occupied, one below is free."""
    data = np.zeros((10, 10), dtype=np.int8)
    data[1, 1], data[1, 3] = 65, 64
    grid = OccupancyMap(data, resolution=1.0)
    xy = np.array([[5.0, 8.0], [5.0, 8.0001], [1.5, 1.5], [3.5, 1.5]])
    robot = np.array([[5.0, 3.0], [5.0, 3.0], [1.5, 2.5], [3.5, 2.5]])
    obs = Observations.create(np.arange(4), xy, robot_xy=robot)
    status = preprocess(obs, max_range=5.0, occupancy=grid)
    assert status.tolist() == ["kept", "out_of_range", "occupied", "kept"]


def test_a_range_below_a_metre_is_a_range():
    obs = Observations.create([0, 1], [[0.3, 0.0], [0.6, 0.0]], robot_xy=[[0.0, 0.0], [0.0, 0.0]])
    assert preprocess(obs, max_range=0.5).tolist() == ["kept", "out_of_range"]
