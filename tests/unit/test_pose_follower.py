"""The pull's pose follower keeps to the inside of a staircase pull path's corner: a box
pulled out of a doorway clears the jamb by the few cm the pull planner kept, so cutting
the corner by more catches it."""

from __future__ import annotations

import math

import numpy as np

from namo_cli.params import Params, RobotParams, SimParams, with_overrides
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.sim.pose_follower import follow_pose_path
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


def _inner_cut(sim: SimParams) -> float:
    """Largest distance [m] by which the robot cuts inside the staircase's corner (toward
    the jamb a pull out of a doorway turns round)."""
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
    cut = 0.0
    with World.from_scene(scene, ROBOT, sim, start_pose=(2.5, 1.5, 0.0)) as world:
        robot = world.robot
        assert robot is not None
        robot.attach(world.box_ids["b1"])

        def record(w: World) -> None:
            nonlocal cut
            x, y, _ = w.robot.pose()
            if x > 2.25 + 1e-3 and y < 1.5 - 1e-3:  # inside the corner
                cut = max(cut, _distance_to_polyline(np.array([x, y]), path[:, :2]))

        res = follow_pose_path(world, robot, path, lever, ROBOT, sim, budget_s=30.0, on_step=record)
        assert res.reached, res.reason
        assert math.dist(robot.pose()[:2], path[-1, :2]) <= 0.02
    return cut


def test_the_shipped_pull_follower_keeps_inside_the_planners_clearance() -> None:
    """It cuts inside the corner by less than 2 cm (the planner keeps 3 cm)."""
    assert _inner_cut(SimParams()) < 0.02


def test_a_long_carrot_cuts_the_corner_by_more() -> None:
    """The 0.3 m carrot of before cuts it by several cm (what caught boxes on jambs), so
    the test above can fail."""
    cutting = with_overrides(Params(), ["sim.pull_lookahead_m=0.3"]).sim
    assert _inner_cut(cutting) > 0.05
