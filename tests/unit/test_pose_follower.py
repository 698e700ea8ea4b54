"""The pull's pose follower tracks the corners of a staircase pull path: a box pulled out
of a doorway clears the jamb by the few cm the pull planner kept, so cutting a corner by
more catches it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from namo_cli.params import Params, RobotParams, SimParams, with_overrides
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.sim.pose_follower import corner_speed_profile, follow_pose_path
from namo_cli.sim.world import World

ROBOT = RobotParams()


def _staircase() -> np.ndarray:
    """A pull path as the lattice planner makes them: 2.5 cm steps, left, then a diagonal
    step, then straight down (robot yaw 0 throughout)."""
    left = [(2.5 - 0.025 * k, 1.5) for k in range(10)]
    down = [(2.25, 1.475 - 0.025 * k) for k in range(16)]
    return np.array([(x, y, 0.0) for x, y in left + down])


def _distance_to_polyline(p: np.ndarray, line: np.ndarray) -> float:
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-12), 0, 1)
    return float(np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1)))


def _max_deviation(sim: SimParams) -> float:
    path = _staircase()
    lever = ROBOT.radius_m + sim.grasp_standoff_m + 0.15
    box = MovableBox("b1", 2.5 + lever, 1.5, 0.3, 0.3, 0.0, 5.0)
    scene = Scene(
        name="pull",
        kind="custom",
        width_m=4.0,
        height_m=3.0,
        start_region=Rect(0.3, 0.3, 1.0, 1.0),
        goal_region=Rect(3.0, 2.0, 3.7, 2.7),
        boxes=(box,),
    )
    deviations: list[float] = []
    with World.from_scene(scene, ROBOT, sim, start_pose=(2.5, 1.5, 0.0)) as world:
        robot = world.robot
        assert robot is not None
        robot.attach(world.box_ids["b1"])

        def record(w: World) -> None:
            deviations.append(_distance_to_polyline(np.array(w.robot.pose()[:2]), path[:, :2]))

        res = follow_pose_path(world, robot, path, lever, ROBOT, sim, budget_s=30.0, on_step=record)
        assert res.reached, res.reason
        assert math.dist(robot.pose()[:2], path[-1, :2]) <= 0.02
    return max(deviations)


def test_the_shipped_pull_follower_cuts_a_corner_by_less_than_a_cell() -> None:
    """Within 1.5 cm of the path at the corner (the planner keeps 3 cm, of which the
    raster may eat 1.2 cm)."""
    assert _max_deviation(SimParams()) < 0.015


def test_a_long_carrot_cuts_the_corner_by_more() -> None:
    """The follower of before (a 0.3 m carrot, no slowing into corners): it cuts the
    corner by several cm (the behaviour that caught boxes on jambs), so the test above can
    fail."""
    cutting = with_overrides(
        Params(), ["sim.pull_lookahead_m=0.3", "sim.pull_corner_deviation_m=100"]
    ).sim
    assert _max_deviation(cutting) > 0.025


def test_the_speed_profile_slows_into_a_right_angle_only() -> None:
    """Cruise on a straight line and along the lattice's 45-degree zigzag of a diagonal
    pull; at a right angle the speed the overshoot bound allows, sqrt(2 a d)."""
    brake, dev, cruise = 0.8, 0.01, 0.5
    straight = np.column_stack([np.linspace(0, 1, 41), np.zeros(41)])
    _, v = corner_speed_profile(straight, cruise, brake, dev)
    assert np.allclose(v, cruise)
    zig = [(0.0, 0.0)]
    for k in range(20):  # a 26.6-degree diagonal on a 2.5 cm lattice: straight, diagonal
        x, y = zig[-1]
        zig.append((x + 0.025, y + (0.025 if k % 2 else 0.0)))
    _, v = corner_speed_profile(np.array(zig), cruise, brake, dev)
    assert v[5:-5].min() > 0.9 * cruise
    corner = np.array(
        [(x, 0.0) for x in np.linspace(0, 0.5, 21)][:-1]
        + [(0.5, y) for y in np.linspace(0, 0.5, 21)]
    )
    s, v = corner_speed_profile(corner, cruise, brake, dev)
    at = int(np.argmin(np.abs(s - 0.5)))
    assert v[at] == pytest.approx(math.sqrt(2 * brake * dev), rel=0.05)
    assert v[0] == pytest.approx(cruise)  # braking starts only as far back as it must
