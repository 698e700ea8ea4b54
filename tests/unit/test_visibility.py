"""The visibility map M_visi: grid lidar, the free-space polygon, box shadows."""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.geometry.grid import GridSpec, rasterize_aabb, rasterize_rectangle
from namo_cli.geometry.visibility import (
    grid_lidar_ranges,
    ray_angles,
    visibility_from_ranges,
    visibility_map,
)

RES = 0.05
SPEC = GridSpec.covering(8.0, 6.0, RES)  # 120 x 160 cells


def _walls(spec: GridSpec = SPEC) -> np.ndarray:
    """A closed room: 0.1 m walls along the map's edges."""
    w, h = spec.shape[1] * spec.resolution_m, spec.shape[0] * spec.resolution_m
    inner = rasterize_aabb(spec, 0.1, 0.1, w - 0.1, h - 0.1)
    return ~inner


def _seen(vis: np.ndarray, x: float, y: float) -> bool:
    return bool(vis[SPEC.world_to_cell(x, y)])


def test_ray_angle_convention_and_wall_ranges() -> None:
    ranges = grid_lidar_ranges(_walls(), SPEC, 2.0, 3.0, n_rays=4, range_m=10.0)
    # Ray 0 along +x, ray 1 along +y, ray 2 along -x, ray 3 along -y.
    np.testing.assert_allclose(ranges, [5.9, 2.9, 1.9, 2.9], atol=1e-9)
    np.testing.assert_allclose(ray_angles(4), [0.0, np.pi / 2, np.pi, 3 * np.pi / 2])


def test_range_limit_and_off_map_blocks() -> None:
    empty = np.zeros(SPEC.shape, dtype=bool)
    ranges = grid_lidar_ranges(empty, SPEC, 4.0, 3.0, n_rays=360, range_m=2.0)
    assert np.allclose(ranges, 2.0)
    far = grid_lidar_ranges(empty, SPEC, 4.0, 3.0, n_rays=4, range_m=50.0)
    np.testing.assert_allclose(far, [4.0, 3.0, 4.0, 3.0])  # the map edge stops rays
    vis = visibility_map(empty, empty, None, SPEC, 4.0, 3.0, n_rays=360, range_m=2.0)
    assert _seen(vis, 5.8, 3.0) and not _seen(vis, 6.2, 3.0)
    assert _seen(vis, 4.0 + 1.3, 3.0 + 1.3) and not _seen(vis, 4.0 + 1.5, 3.0 + 1.5)


def test_sensor_inside_obstacle_sees_nothing() -> None:
    walls = _walls()
    assert (grid_lidar_ranges(walls, SPEC, 0.05, 3.0) == 0.0).all()
    assert not visibility_map(walls, walls & False, None, SPEC, 0.05, 3.0).any()


def test_diagonal_ray_does_not_slip_between_corner_cells() -> None:
    spec = GridSpec((10, 10), 1.0)
    occ = np.zeros((10, 10), dtype=bool)
    occ[5, 6] = True
    occ[6, 5] = True
    ranges = grid_lidar_ranges(occ, spec, 5.5, 5.5, n_rays=8, range_m=20.0)
    assert ranges[1] == pytest.approx(np.sqrt(2) * 0.5)  # the 45 degree ray stops at the corner


def test_open_room_has_no_holes_at_full_range() -> None:
    walls = _walls()
    none = np.zeros(SPEC.shape, dtype=bool)
    vis = visibility_map(walls, none, None, SPEC, 4.0, 3.0, n_rays=360, range_m=5.0)
    xs, ys = SPEC.cell_centres()
    # Every free cell centre is within 5 m here, and 360 rays leave no gaps; only the
    # room's corner cells fall outside the chord between the two rays that bracket them.
    assert not (vis & walls).any()
    missed = ~walls & ~vis
    assert missed.sum() <= 4
    corners = [(0.1, 0.1), (7.9, 0.1), (0.1, 5.9), (7.9, 5.9)]
    near_corner = np.min([np.hypot(xs - cx, ys - cy) for cx, cy in corners], axis=0) < 0.1
    assert not (missed & ~near_corner).any()
    sparse = visibility_map(walls, none, None, SPEC, 4.0, 3.0, n_rays=36, range_m=5.0)
    assert sparse[(np.hypot(xs - 4.0, ys - 3.0) < 2.5) & ~walls].all()


def test_box_casts_a_shadow() -> None:
    walls = _walls()
    box = rasterize_rectangle(SPEC, (4.0, 3.0), (0.4, 0.4))
    vis = visibility_map(walls, box, None, SPEC, 2.0, 3.0)
    assert not _seen(vis, 5.0, 3.0)  # behind the box
    assert not _seen(vis, 7.5, 3.0)
    assert _seen(vis, 5.0, 4.0)  # beside the shadow
    assert _seen(vis, 3.5, 3.0)  # in front of the box
    assert not vis[box].any()  # a box that is not the target is not free space
    assert not vis[walls].any()


def test_target_footprint_is_clear_but_still_shadows() -> None:
    walls = _walls()
    target = rasterize_rectangle(SPEC, (4.0, 3.0), (0.4, 0.4))
    other = rasterize_rectangle(SPEC, (3.0, 4.5), (0.4, 0.4))
    boxes = target | other
    vis = visibility_map(walls, boxes, target, SPEC, 2.0, 3.0)
    assert vis[target].all()
    assert not vis[other].any()
    assert not _seen(vis, 5.0, 3.0)  # the target still hides what is behind it
    assert not _seen(vis, 3.75, 5.5)  # so does the other box
    # Passing the target separately from boxes gives the same map.
    alone = visibility_map(walls, other, target, SPEC, 2.0, 3.0)
    np.testing.assert_array_equal(alone, vis)


def test_walls_block_view_into_next_room() -> None:
    walls = _walls()
    # An interior wall at x = 4 m with a door at y 2.5-3.5 m.
    walls |= rasterize_aabb(SPEC, 3.95, 0.0, 4.05, 2.5) | rasterize_aabb(SPEC, 3.95, 3.5, 4.05, 6)
    none = np.zeros(SPEC.shape, dtype=bool)
    vis = visibility_map(walls, none, None, SPEC, 2.0, 3.0)
    assert _seen(vis, 6.0, 3.0)  # through the door
    assert not _seen(vis, 6.0, 1.0)  # behind the wall
    assert not _seen(vis, 5.0, 5.5)


def test_from_ranges_partial_scan_keeps_the_sensor() -> None:
    # A 90 degree sector of 4 m: the polygon must include the apex.
    angles = np.linspace(0.0, np.pi / 2, 46)
    ranges = np.full(46, 2.0)
    vis = visibility_from_ranges(ranges, angles, 2.0, 2.0, SPEC)
    assert _seen(vis, 2.02, 2.02)
    assert _seen(vis, 3.0, 3.0)
    assert not _seen(vis, 1.0, 3.0) and not _seen(vis, 3.0, 1.0)
    occupied = np.zeros(SPEC.shape, dtype=bool)
    occupied[SPEC.world_to_cell(3.0, 3.0)] = True
    assert not _seen(visibility_from_ranges(ranges, angles, 2.0, 2.0, SPEC, occupied), 3.0, 3.0)


def test_from_ranges_accepts_unordered_rays() -> None:
    walls = _walls()
    box = rasterize_rectangle(SPEC, (4.0, 3.0), (0.4, 0.4))
    angles = ray_angles(360)
    ranges = grid_lidar_ranges(walls | box, SPEC, 2.0, 3.0)
    perm = np.random.default_rng(0).permutation(360)
    a = visibility_from_ranges(ranges, angles, 2.0, 3.0, SPEC)
    b = visibility_from_ranges(ranges[perm], angles[perm] - 2 * np.pi, 2.0, 3.0, SPEC)
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError):
        visibility_from_ranges(ranges[:10], angles, 2.0, 3.0, SPEC)
