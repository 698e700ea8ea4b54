"""The PID path follower: reaching, corners, dragging a box, monitor, budget, stuck."""

from __future__ import annotations

import math

import numpy as np
import pytest

from namo_cli.params import RobotParams, SimParams
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.sim.follower import Polyline, follow_path
from namo_cli.sim.world import World

ROBOT = RobotParams()
SIM = SimParams()


def _world(
    start: tuple[float, float, float],
    boxes: tuple[MovableBox, ...] = (),
    static: tuple[Rect, ...] = (),
) -> World:
    scene = Scene(
        name="follow",
        kind="custom",
        width_m=4.0,
        height_m=3.0,
        start_region=Rect(0.3, 0.3, 1.0, 1.0),
        goal_region=Rect(3.0, 2.0, 3.7, 2.7),
        boxes=boxes,
        static=static,
    )
    return World.from_scene(scene, ROBOT, SIM, start_pose=start)


def test_reaches_the_end_of_an_l_shaped_path_and_reports_time() -> None:
    path = np.array([[0.8, 0.8], [2.3, 0.8], [2.3, 1.8]])
    with _world((0.8, 0.8, 0.4)) as world:
        assert world.robot is not None
        res = follow_path(world, world.robot, path, ROBOT, SIM)
        assert res.reached and res.reason == "reached"
        assert math.dist(res.final_xy, (2.3, 1.8)) <= SIM.goal_tolerance_m
        assert math.dist(world.robot.pose()[:2], (2.3, 1.8)) <= SIM.goal_tolerance_m
        # 2.5 m at 0.5 m/s is 5 s; accelerating, braking and the corner add a little
        assert res.time_s == pytest.approx(world.time_s)
        assert 5.0 < res.time_s < 6.5
        assert res.max_cross_track_m < 0.15  # the corner is not cut by much
        assert world.robot.pose()[2] == pytest.approx(0.4, abs=0.01)  # yaw held
        assert math.hypot(*world.robot.velocity()[:2]) < 0.02  # at rest


def test_drags_a_held_box_along_the_path() -> None:
    box = MovableBox("b1", 2.5 + ROBOT.radius_m + 0.05 + 0.2, 1.5, 0.4, 0.4, 0.0, 5.0)
    with _world((2.5, 1.5, 0.0), boxes=(box,)) as world:
        robot = world.robot
        assert robot is not None
        robot.attach(world.box_ids["b1"])
        # backwards, then sideways: the base pulls without turning
        path = np.array([[2.5, 1.5], [1.5, 1.5], [1.5, 1.0]])
        res = follow_path(world, robot, path, ROBOT, SIM)
        assert res.reached
        x, y, yaw = world.box_pose("b1")
        rx, ry, _ = robot.pose()
        assert (x - rx, y - ry) == pytest.approx((box.x_m - 2.5, 0.0), abs=0.01)
        assert yaw == pytest.approx(0.0, abs=0.01)
        assert world.box_height("b1") == pytest.approx(0.2, abs=3e-3)


def test_monitor_runs_at_its_period_and_can_stop_the_robot() -> None:
    with _world((0.5, 1.5, 0.0)) as world:
        assert world.robot is not None
        t0 = world.time_s
        calls: list[float] = []

        def monitor(w: World) -> bool:
            calls.append(w.time_s - t0)
            return calls[-1] >= 1.0 - 1e-9

        path = np.array([[0.5, 1.5], [3.5, 1.5]])
        res = follow_path(world, world.robot, path, ROBOT, SIM, monitor=monitor)
        assert res.reason == "monitor" and not res.reached
        assert calls == pytest.approx(np.arange(1, 11) * 0.1, abs=1e-9)
        # stopped at 1.0 s, then braked from 0.5 m/s at 1 m/s^2 (0.5 s)
        assert res.time_s == pytest.approx(1.5, abs=0.05)
        assert 0.5 + 0.3 < world.robot.pose()[0] < 0.5 + 0.6
        assert math.hypot(*world.robot.velocity()[:2]) < 0.02


def test_budget_exhaustion_fails_with_a_reason() -> None:
    with _world((0.5, 1.5, 0.0)) as world:
        assert world.robot is not None
        path = np.array([[0.5, 1.5], [3.5, 1.5]])
        res = follow_path(world, world.robot, path, ROBOT, SIM, budget_s=1.0)
        assert res.reason == "budget" and not res.reached
        assert 1.0 <= res.time_s <= 1.6


def test_blocked_path_fails_as_stuck() -> None:
    wall = (Rect(1.8, 0.0, 2.0, 3.0),)
    with _world((0.8, 1.5, 0.0), static=wall) as world:
        assert world.robot is not None
        path = np.array([[0.8, 1.5], [3.0, 1.5]])
        res = follow_path(world, world.robot, path, ROBOT, SIM, stuck_s=1.0)
        assert res.reason == "stuck" and not res.reached
        assert res.final_xy[0] == pytest.approx(1.8 - ROBOT.radius_m, abs=0.01)
        assert res.time_s < 4.0


def test_a_single_point_path_is_reached() -> None:
    with _world((1.0, 1.0, 0.0)) as world:
        assert world.robot is not None
        res = follow_path(world, world.robot, np.array([[1.6, 1.4]]), ROBOT, SIM)
        assert res.reached
        assert math.dist(res.final_xy, (1.6, 1.4)) <= SIM.goal_tolerance_m


def test_polyline_drops_collinear_points_and_projects() -> None:
    # an A*-like path: grid steps along x, then along y
    xs = [(0.1 * i, 0.0) for i in range(11)] + [(1.0, 0.1 * j) for j in range(1, 6)]
    line = Polyline(np.array(xs))
    np.testing.assert_allclose(line.points, [(0.0, 0.0), (1.0, 0.0), (1.0, 0.5)], atol=1e-12)
    assert line.length_m == pytest.approx(1.5)
    s, seg, err, tx, ty = line.project(0.4, 0.1, 0, 0.0, 1.0)
    assert (s, seg, err, tx, ty) == pytest.approx((0.4, 0, 0.1, 1.0, 0.0))
    s, seg, err, _, _ = line.project(1.05, 0.3, 0, 0.4, 1.0)
    assert (s, seg, err) == pytest.approx((1.3, 1, -0.05))
    assert line.point_at(1.2, 0) == pytest.approx((1.0, 0.2))
    assert line.point_at(9.0) == (1.0, 0.5)
