"""Pull paths for robot + box, and the grasp pose."""

from __future__ import annotations

import math

import numpy as np

from namo_cli.geometry.grid import GridSpec, rasterize_aabb, rasterize_rectangle
from namo_cli.planning.motion import grasp_pose, plan_pull

RES = 0.025


def corridor_with_alcove() -> tuple[GridSpec, np.ndarray]:
    """A 1.2 m corridor along x (y 0.9-2.1) with a 1 m x 0.9 m alcove above x 3-4."""
    spec = GridSpec.covering(6.0, 3.0, RES)
    occ = rasterize_aabb(spec, 0, 0, 6, 0.9)
    occ |= rasterize_aabb(spec, 0, 2.1, 3.0, 3)
    occ |= rasterize_aabb(spec, 4.0, 2.1, 6, 3)
    return spec, occ


def footprint_hits(spec, occ, robot_pose, box_pose, size) -> bool:
    xs, ys = spec.cell_centres()
    disc = (xs - robot_pose[0]) ** 2 + (ys - robot_pose[1]) ** 2 <= (0.25 - RES) ** 2
    shrunk = (size[0] - 2 * RES, size[1] - 2 * RES)
    box = rasterize_rectangle(spec, box_pose[:2], shrunk, box_pose[2])
    return bool((occ & (disc | box)).any())


def test_grasp_pose_faces_the_robot() -> None:
    g = grasp_pose((3.5, 1.5, 0.0), (0.4, 0.4), (1.0, 1.5), 0.25, 0.05)
    assert math.isclose(g[0], 3.5 - 0.2 - 0.25 - 0.05) and math.isclose(g[1], 1.5)
    assert math.isclose(math.cos(g[2]), 1.0, abs_tol=1e-9)  # facing +x, towards the box
    g = grasp_pose((3.5, 1.5, 0.0), (0.4, 0.4), (3.4, 0.0), 0.25, 0.05)
    assert math.isclose(g[1], 1.5 - 0.5) and math.isclose(g[0], 3.5)


def test_pull_into_the_alcove_is_collision_free_and_ends_on_the_stock_pose() -> None:
    spec, occ = corridor_with_alcove()
    box, size = (3.5, 1.5, 0.0), (0.4, 0.4)
    g = grasp_pose(box, size, (1.0, 1.5), 0.25, 0.05)
    plan = plan_pull(occ, spec, g[:2], g[2], box, size, (3.5, 2.55), 0.25)
    assert plan is not None
    assert np.allclose(plan.box_poses[-1, :2], (3.5, 2.55))
    assert np.allclose(plan.robot_poses[0, :2], g[:2])
    # the box's yaw ends on a symmetry of the square box
    assert math.isclose(math.remainder(plan.box_poses[-1, 2], math.pi / 2), 0.0, abs_tol=1e-9)
    for robot_pose, box_pose in zip(plan.robot_poses, plan.box_poses, strict=True):
        assert not footprint_hits(spec, occ, robot_pose, box_pose, size)
    # the box stays at its grasp offset from the robot all along
    offsets = np.hypot(*(plan.box_poses[:, :2] - plan.robot_poses[:, :2]).T)
    assert np.allclose(offsets, offsets[0], atol=0.03)


def test_no_pull_into_a_closed_pocket() -> None:
    spec, occ = corridor_with_alcove()
    occ |= rasterize_aabb(spec, 3.0, 2.1, 4.0, 2.2)  # wall the alcove off
    box, size = (3.5, 1.5, 0.0), (0.4, 0.4)
    g = grasp_pose(box, size, (1.0, 1.5), 0.25, 0.05)
    assert plan_pull(occ, spec, g[:2], g[2], box, size, (3.5, 2.55), 0.25) is None


def test_cached_footprints_give_the_same_pulls() -> None:
    """The belief's footprint cache is filled by one stock pose and read by the next: the
    plans are those made without it, array for array."""
    from namo_cli.belief import PlanningCache

    spec, occ = corridor_with_alcove()
    box, size = (3.5, 1.5, 0.0), (0.4, 0.6)
    g = grasp_pose(box, size, (1.0, 1.5), 0.25, 0.05)
    cache = PlanningCache(max_items=128)
    for stock in [(3.5, 2.55), (3.3, 2.5), (3.5, 2.55), (5.0, 1.5)]:
        for clearance in (0.03, 0.0):
            plain = plan_pull(occ, spec, g[:2], g[2], box, size, stock, 0.25, clearance_m=clearance)
            cached = plan_pull(
                occ, spec, g[:2], g[2], box, size, stock, 0.25, clearance_m=clearance, cache=cache
            )
            assert (plain is None) == (cached is None)
            if plain is not None:
                assert np.array_equal(plain.robot_poses, cached.robot_poses)
                assert np.array_equal(plain.box_poses, cached.box_poses)
    assert 0 < len(cache) <= 2 * 16  # one entry per box footprint of the one grasp


def test_the_planning_cache_is_shared_and_bounded() -> None:
    import copy

    from namo_cli.belief import PlanningCache

    cache = PlanningCache(max_items=2)
    for k in "abc":
        cache[k] = k
    cache["c"] = "again"  # a key already there evicts nothing
    assert list(cache) == ["b", "c"]
    assert copy.deepcopy(cache) is cache and copy.copy(cache) is cache
