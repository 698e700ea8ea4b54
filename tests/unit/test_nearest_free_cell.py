"""``nearest_free_cell`` searches growing windows; it must pick the cell a search of the
whole grid picks (the nearest, the first of the nearest in row-major order)."""

from __future__ import annotations

import numpy as np

from namo_cli.geometry.grid import GridSpec
from namo_cli.scenes.raster import nearest_free_cell


def whole_grid(free, spec, x, y, within=None):
    candidates = free if within is None else free & within
    rows, cols = np.nonzero(candidates)
    if rows.size == 0:
        return None
    r, c = spec.world_to_cell(x, y)
    k = int(np.argmin((rows - r) ** 2 + (cols - c) ** 2))
    return int(rows[k]), int(cols[k])


def test_the_window_search_picks_the_whole_grid_search_cell() -> None:
    rng = np.random.default_rng(1)
    spec = GridSpec((300, 400), 0.025, 0.0, 0.0)
    for density in (0.9, 0.3, 0.01, 0.0005, 0.0):
        free = rng.random(spec.shape) < density
        within = rng.random(spec.shape) < 0.5
        for _ in range(40):
            # Inside the map, and off it (a start beside the map's edge).
            x, y = rng.uniform(-3.0, 13.0), rng.uniform(-3.0, 10.5)
            for region in (None, within):
                assert nearest_free_cell(free, spec, x, y, region) == whole_grid(
                    free, spec, x, y, region
                )


def test_ties_go_to_the_first_cell_in_row_major_order() -> None:
    spec = GridSpec((50, 50), 0.1, 0.0, 0.0)
    free = np.zeros(spec.shape, dtype=bool)
    free[20, 30] = free[30, 20] = free[30, 30] = free[20, 20] = True
    x, y = spec.cells_to_world(np.array([[25, 25]]))[0]
    assert nearest_free_cell(free, spec, x, y) == (20, 20)
