"""The grid convention: conversions, rectangle rasterisation, window crops."""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.geometry.grid import GridSpec, crop_window, rasterize_aabb, rasterize_rectangle


def test_covering_shape_is_rows_by_cols() -> None:
    spec = GridSpec.covering(width_m=3.0, height_m=2.0, resolution_m=0.025)
    assert spec.shape == (80, 120)


@pytest.mark.parametrize("origin", [(0.0, 0.0), (-1.3, 2.7)])
def test_cell_world_round_trip(origin: tuple[float, float]) -> None:
    spec = GridSpec((50, 70), 0.05, origin_x_m=origin[0], origin_y_m=origin[1])
    rng = np.random.default_rng(0)
    for row, col in rng.integers(0, 50, size=(40, 2)):
        x, y = spec.cell_to_world(row, col)
        assert spec.world_to_cell(x, y) == (row, col)
    # Column follows x, row follows y, and the centre is half a cell in.
    assert spec.cell_to_world(0, 0) == pytest.approx((origin[0] + 0.025, origin[1] + 0.025))
    assert spec.cell_to_world(2, 5) == pytest.approx((origin[0] + 0.275, origin[1] + 0.125))


def test_world_to_cell_floors_below_origin() -> None:
    spec = GridSpec((10, 10), 0.1)
    assert spec.world_to_cell(-0.01, 0.05) == (0, -1)
    assert not spec.contains(0, -1)
    assert spec.contains(9, 9) and not spec.contains(10, 0)


def test_cells_to_world_matches_cell_to_world() -> None:
    spec = GridSpec((20, 30), 0.1, origin_x_m=1.0, origin_y_m=-2.0)
    cells = np.array([[0, 0], [3, 7], [19, 29]])
    pts = spec.cells_to_world(cells)
    for (r, c), (x, y) in zip(cells, pts, strict=True):
        assert (x, y) == pytest.approx(spec.cell_to_world(r, c))


def test_cell_centres_grid() -> None:
    spec = GridSpec((4, 6), 0.5, origin_x_m=1.0)
    xs, ys = spec.cell_centres()
    assert xs.shape == ys.shape == (4, 6)
    assert xs[2, 3] == pytest.approx(spec.cell_to_world(2, 3)[0])
    assert ys[2, 3] == pytest.approx(spec.cell_to_world(2, 3)[1])


@pytest.mark.parametrize("yaw", [0.0, 0.3, np.pi / 4, 1.2])
def test_rectangle_area_matches_size(yaw: float) -> None:
    spec = GridSpec((200, 200), 0.025)
    mask = rasterize_rectangle(spec, (2.5, 2.5), (0.5, 0.3), yaw)
    expected = 0.5 * 0.3 / 0.025**2
    assert mask.sum() == pytest.approx(expected, rel=0.08)


def test_rectangle_rotation_swaps_extent() -> None:
    spec = GridSpec((200, 200), 0.025)
    flat = rasterize_rectangle(spec, (2.5, 2.5), (1.0, 0.2), 0.0)
    upright = rasterize_rectangle(spec, (2.5, 2.5), (1.0, 0.2), np.pi / 2)
    rows_flat = np.flatnonzero(flat.any(axis=1))
    cols_flat = np.flatnonzero(flat.any(axis=0))
    rows_up = np.flatnonzero(upright.any(axis=1))
    cols_up = np.flatnonzero(upright.any(axis=0))
    # Long side along x (columns) before rotation, along y (rows) after.
    assert len(cols_flat) == 40 and len(rows_flat) == 8
    assert len(rows_up) == 40 and len(cols_up) == 8
    # A 45 degree box is a diamond: its corner cell row is not full.
    diag = rasterize_rectangle(spec, (2.5, 2.5), (0.5, 0.5), np.pi / 4)
    top = np.flatnonzero(diag.any(axis=1)).max()
    assert diag[top].sum() <= 3


def test_rectangle_off_map_is_empty_and_clipped() -> None:
    spec = GridSpec((40, 40), 0.1)
    assert not rasterize_rectangle(spec, (-5.0, -5.0), (1.0, 1.0)).any()
    corner = rasterize_rectangle(spec, (0.0, 0.0), (1.0, 1.0))
    assert corner.sum() == 25  # the quarter inside the map, 5x5 cells
    assert corner[:5, :5].all()


def test_aabb_equals_rectangle() -> None:
    spec = GridSpec((60, 60), 0.05)
    a = rasterize_aabb(spec, 0.5, 0.7, 1.5, 1.0)
    b = rasterize_rectangle(spec, (1.0, 0.85), (1.0, 0.3), 0.0)
    np.testing.assert_array_equal(a, b)


def test_crop_window_centre_and_fill() -> None:
    grid = np.arange(100).reshape(10, 10)
    win = crop_window(grid, (5, 5), 4, fill=-1)
    assert win.shape == (4, 4)
    assert win[2, 2] == grid[5, 5]  # even size: the centre cell sits at size // 2
    np.testing.assert_array_equal(win, grid[3:7, 3:7])
    corner = crop_window(grid, (0, 0), 4, fill=-1)
    assert corner[2, 2] == grid[0, 0]
    assert (corner[:2, :] == -1).all() and (corner[:, :2] == -1).all()
    np.testing.assert_array_equal(corner[2:, 2:], grid[:2, :2])


def test_crop_window_odd_and_far_off_map() -> None:
    grid = np.zeros((10, 10), dtype=bool)
    grid[9, 9] = True
    win = crop_window(grid, (9, 9), 5, fill=True)
    assert win.dtype == bool
    assert win[2, 2]
    assert win[3:, :].all() and win[:, 3:].all()
    assert crop_window(grid, (100, 100), 6, fill=True).all()
