"""The path map M_path: the path swept by the robot disc."""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.geometry.grid import GridSpec
from namo_cli.geometry.pathmap import dilated_path, path_map

SPEC = GridSpec((80, 80), 0.025)


def test_straight_path_width() -> None:
    cells = np.array([[40, c] for c in range(20, 61)])
    band = dilated_path(SPEC, cells, 0.25)  # 10 cells
    assert np.flatnonzero(band[:, 40]).tolist() == list(range(30, 51))  # 2 * 10 + 1 rows
    # The ends are rounded: a disc of 10 cells around each end cell.
    assert band[40, 10] and not band[40, 9]
    assert band[40, 70] and not band[40, 71]
    assert band[34, 68] and not band[31, 70]  # 6-8-10 inside, 9-10 outside


def test_sparse_polyline_equals_dense_path() -> None:
    dense = np.array([[10 + k, 10 + k] for k in range(50)] + [[59, 10 + 50 + k] for k in range(10)])
    sparse = np.array([[10, 10], [59, 59], [59, 69]])
    np.testing.assert_array_equal(dilated_path(SPEC, dense, 0.2), dilated_path(SPEC, sparse, 0.2))


def test_distance_threshold_matches_brute_force() -> None:
    cells = np.array([[20, 15], [50, 60]])
    band = dilated_path(SPEC, cells, 0.15)
    rows, cols = np.mgrid[:80, :80]
    # Distance of each cell centre to the segment, in cells.
    p, q = cells[0].astype(float), cells[1].astype(float)
    d = q - p
    t = np.clip(((rows - p[0]) * d[0] + (cols - p[1]) * d[1]) / (d @ d), 0, 1)
    dist = np.hypot(rows - (p[0] + t * d[0]), cols - (p[1] + t * d[1]))
    # The rasterised line is within half a cell of the true segment.
    assert band[dist <= 6 - 0.75].all()
    assert not band[dist > 6 + 0.75].any()


def test_single_cell_is_a_disc_and_empty_path_is_empty() -> None:
    band = dilated_path(SPEC, np.array([[40, 40]]), 0.1)
    rows, cols = np.mgrid[:80, :80]
    np.testing.assert_array_equal(band, np.hypot(rows - 40, cols - 40) <= 4)
    assert not dilated_path(SPEC, np.zeros((0, 2), dtype=int), 0.25).any()


def test_path_partly_off_the_window() -> None:
    # A global path crossing a local window: cells outside still sweep into it.
    cells = np.array([[-30, 40], [110, 40]])
    band = dilated_path(SPEC, cells, 0.1)
    assert band[:, 36:45].all() and not band[:, :36].any() and not band[:, 45:].any()
    # Just beside the window, the disc reaches in.
    beside = dilated_path(SPEC, np.array([[40, -3]]), 0.1)
    assert beside[40, 0] and beside[40, 1] and not beside[40, 2]
    assert not dilated_path(SPEC, np.array([[40, -20]]), 0.1).any()


def test_path_map_is_the_complement() -> None:
    cells = np.array([[40, 5], [40, 75]])
    m = path_map(SPEC, cells, 0.25)
    assert m.dtype == bool
    np.testing.assert_array_equal(m, ~dilated_path(SPEC, cells, 0.25))
    assert not m[40, 40] and m[0, 0]
    assert m.sum() == pytest.approx(80 * 80 - 21 * 80, abs=2 * 21)
