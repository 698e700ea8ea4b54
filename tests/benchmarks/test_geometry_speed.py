"""Speed of the grid-geometry pieces every stage leans on.

Run with ``pytest tests/benchmarks --benchmark-enable``. In normal runs pyproject's
``--benchmark-disable`` makes each benchmark a single call, so they double as smoke
tests of the full-size maps. numba kernels are compiled (or loaded from the on-disk
cache) before timing.
"""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.geometry.astar import shortest_path
from namo_cli.geometry.grid import GridSpec, rasterize_aabb, rasterize_rectangle
from namo_cli.geometry.inflate import inflate
from namo_cli.geometry.social import social_cost_map
from namo_cli.geometry.visibility import (
    grid_lidar_ranges,
    ray_angles,
    visibility_from_ranges,
    visibility_map,
)
from namo_cli.params import SocialParams

pytestmark = pytest.mark.benchmark(group="geometry")

RES = 0.025


def _office(size_px: int) -> tuple[GridSpec, np.ndarray]:
    """Outer walls, two interior walls with doors, and seeded clutter."""
    spec = GridSpec((size_px, size_px), RES)
    side = size_px * RES
    static = ~rasterize_aabb(spec, 0.1, 0.1, side - 0.1, side - 0.1)
    third = side / 3
    static |= rasterize_aabb(spec, third, 0.0, third + 0.1, side - 1.2)
    static |= rasterize_aabb(spec, 2 * third, 1.2, 2 * third + 0.1, side)
    rng = np.random.default_rng(0)
    for _ in range(size_px // 40):
        x, y = rng.uniform(0.5, side - 0.5, size=2)
        static |= rasterize_rectangle(spec, (x, y), tuple(rng.uniform(0.2, 0.6, size=2)))
    return spec, static


def test_astar_400(benchmark) -> None:
    spec, static = _office(400)
    free = ~inflate(static, 0.25, RES)
    start, goal = spec.world_to_cell(0.8, 0.8), spec.world_to_cell(9.2, 9.2)
    free[start], free[goal] = True, True
    assert shortest_path(free, start, goal, RES) is not None  # compile / load the cache
    path = benchmark(shortest_path, free, start, goal, RES)
    assert path is not None and path.length_m > 11.9  # longer than the diagonal


def test_inflate_800(benchmark) -> None:
    _, static = _office(800)
    blocked = benchmark(inflate, static, 0.25, RES)
    assert blocked.sum() > static.sum()


def test_social_400(benchmark) -> None:
    _, static = _office(400)
    params = SocialParams()
    social_cost_map(static[:50, :50], RES, params)  # compile / load the cache
    cost = benchmark(social_cost_map, static, RES, params)
    assert cost.max() <= 1.0 and cost[~static].min() > 0.0


def test_lidar_ranges_400(benchmark) -> None:
    spec, static = _office(400)
    grid_lidar_ranges(static, spec, 2.0, 5.0)
    ranges = benchmark(grid_lidar_ranges, static, spec, 2.0, 5.0, 360, 5.0)
    assert ranges.shape == (360,) and 0.0 < ranges.min() <= ranges.max() <= 5.0


def test_visibility_polygon_400(benchmark) -> None:
    spec, static = _office(400)
    ranges = grid_lidar_ranges(static, spec, 2.0, 5.0)
    angles = ray_angles(360)
    visibility_from_ranges(ranges, angles, 2.0, 5.0, spec, static)
    seen = benchmark(visibility_from_ranges, ranges, angles, 2.0, 5.0, spec, static)
    assert seen.any() and not (seen & static).any()


def test_visibility_map_400(benchmark) -> None:
    spec, static = _office(400)
    box = rasterize_rectangle(spec, (3.0, 5.0), (0.4, 0.4))
    visibility_map(static, box, box, spec, 2.0, 5.0)
    seen = benchmark(visibility_map, static, box, box, spec, 2.0, 5.0, 360, 5.0)
    assert seen[box].all()


def test_astar_800_no_path(benchmark) -> None:
    """A search that finds no path: the flood-fill check ends it after 16384 expansions
    instead of exhausting the start's component."""
    spec, static = _office(800)
    free = ~inflate(static, 0.25, RES)
    free[:, 400] = False  # a wall with no door
    start, goal = spec.world_to_cell(0.8, 0.8), spec.world_to_cell(19.2, 19.2)
    free[start], free[goal] = True, True
    assert shortest_path(free, start, goal, RES) is None
    assert benchmark(shortest_path, free, start, goal, RES) is None


def test_pull_plan_6m_window(benchmark) -> None:
    """One pull plan (32 footprint overlaps on the 6 m window, then the lattice A*)."""
    from namo_cli.planning.motion import grasp_pose, plan_pull

    spec, static = _office(400)
    box, size = (5.0, 5.0, 0.3), (0.5, 0.4)
    static &= ~rasterize_rectangle(spec, box[:2], (1.6, 1.6), 0.0)  # room around the box
    grasp = grasp_pose(box, size, (4.0, 5.0), 0.25, 0.05)

    def plan():
        return plan_pull(
            static, spec, grasp[:2], grasp[2], box, size, (5.0, 6.2), 0.25, clearance_m=0.03
        )

    assert plan() is not None
    assert benchmark(plan) is not None
