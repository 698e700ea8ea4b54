"""Inflation by the robot radius and the distance transform."""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.geometry.inflate import distance_to_obstacles_m, inflate


def test_single_cell_inflates_to_disc() -> None:
    occ = np.zeros((61, 61), dtype=bool)
    occ[30, 30] = True
    res, radius = 0.05, 0.5  # 10 cells
    blocked = inflate(occ, radius, res)
    rows, cols = np.mgrid[:61, :61]
    disc = np.hypot(rows - 30, cols - 30) <= 10
    # Away from the border (which is an obstacle too) it is exactly the disc.
    inner = (rows >= 12) & (rows <= 48) & (cols >= 12) & (cols <= 48)
    np.testing.assert_array_equal(blocked[inner], disc[inner])
    assert blocked[30, 40] and not blocked[30, 41]
    assert blocked[37, 37] and not blocked[38, 38]  # 9.9 cells vs 11.3


def test_border_counts_as_obstacle() -> None:
    occ = np.zeros((40, 40), dtype=bool)
    res = 0.1
    d = distance_to_obstacles_m(occ, res)
    assert d[0, 20] == pytest.approx(0.1)  # one cell from the off-map wall
    assert d[20, 20] == pytest.approx(2.0)  # 20 cells to the off-map row 40
    blocked = inflate(occ, 0.25, res)
    assert blocked[:2].all() and blocked[:, -2:].all()
    assert not blocked[2:-2, 2:-2].any()


def test_distance_is_zero_on_obstacles_and_euclidean() -> None:
    occ = np.zeros((50, 50), dtype=bool)
    occ[10, 10] = True
    d = distance_to_obstacles_m(occ, 0.02)
    assert d[10, 10] == 0.0
    assert d[13, 14] == pytest.approx(0.1)  # a 3-4-5 triangle, in cells of 0.02 m


def test_inflation_grows_with_radius() -> None:
    rng = np.random.default_rng(3)
    occ = rng.random((40, 40)) < 0.05
    small = inflate(occ, 0.1, 0.05)
    large = inflate(occ, 0.3, 0.05)
    assert (small <= large).all() and large.sum() > small.sum()
    assert (occ <= small).all()
