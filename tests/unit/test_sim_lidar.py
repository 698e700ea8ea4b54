"""The lidar: ranges to walls, ray angles, self-exclusion, and box detection range."""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.params import RobotParams, SensingParams, SimParams
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.sim.lidar import detect_boxes, ray_angles, scan
from namo_cli.sim.world import World

ROBOT = RobotParams()
SIM = SimParams()
SENSING = SensingParams()
CELL = 0.025  # grid resolution [m]


def _world(
    boxes: tuple[MovableBox, ...] = (), start: tuple[float, float, float] = (1.0, 1.5, 0.0)
) -> World:
    scene = Scene(
        name="lidar",
        kind="custom",
        width_m=4.0,
        height_m=3.0,
        start_region=Rect(0.3, 0.3, 1.0, 1.0),
        goal_region=Rect(3.0, 2.0, 3.7, 2.7),
        boxes=boxes,
    )
    return World.from_scene(scene, ROBOT, SIM, start_pose=start)


def test_ranges_to_the_bound_walls() -> None:
    with _world() as world:
        assert world.robot is not None
        lidar = scan(world, world.robot.pose(), SENSING)
        n = SENSING.lidar_rays
        assert lidar.ranges_m.shape == lidar.angles_rad.shape == lidar.hit_body.shape == (n,)
        np.testing.assert_allclose(lidar.angles_rad, 2 * np.pi * np.arange(n) / n)
        # walls at x=0 (1.0 m behind), x=4 (3.0 m ahead), y=0 and y=3 (1.5 m either side)
        assert lidar.ranges_m[0] == pytest.approx(3.0, abs=CELL)
        assert lidar.ranges_m[n // 2] == pytest.approx(1.0, abs=CELL)
        assert lidar.ranges_m[n // 4] == pytest.approx(1.5, abs=CELL)
        assert lidar.ranges_m[3 * n // 4] == pytest.approx(1.5, abs=CELL)
        # a diagonal ray meets the wall at 1.5 / sin(45 deg)
        assert lidar.ranges_m[n // 8] == pytest.approx(1.5 * np.sqrt(2), abs=CELL)
        assert np.all(lidar.hit_body >= 0)  # a closed room: every ray hits a wall
        assert set(lidar.hit_body.tolist()) <= set(world.static_ids)
        ends = lidar.endpoints()
        assert ends[0] == pytest.approx((4.0, 1.5), abs=CELL)


def test_out_of_range_rays_report_no_hit() -> None:
    short = SensingParams(lidar_rays=8, lidar_range_m=1.2, detection_range_m=1.0)
    with _world() as world:
        lidar = scan(world, (1.0, 1.5, 0.0), short)
        assert lidar.hit_body.tolist() == [-1, -1, -1, -1, world.static_ids[0], -1, -1, -1]
        assert lidar.ranges_m[0] == 1.2
        assert lidar.ranges_m[4] == pytest.approx(1.0, abs=CELL)


def test_the_robot_itself_is_not_hit_even_against_a_wall() -> None:
    with _world(start=(ROBOT.radius_m + 0.001, 1.5, 0.0)) as world:
        robot = world.robot
        assert robot is not None
        lidar = scan(world, robot.pose(), SENSING)
        assert robot.body_id not in lidar.hit_body.tolist()
        # the wall the disc touches is seen at the disc's radius
        assert lidar.ranges_m[SENSING.lidar_rays // 2] == pytest.approx(ROBOT.radius_m, abs=0.005)
        assert lidar.ranges_m.min() > ROBOT.radius_m - 0.005


@pytest.mark.parametrize(("face_m", "detected"), [(1.9, True), (2.1, False)])
def test_box_detected_within_the_detection_range(face_m: float, detected: bool) -> None:
    x0 = 0.8
    box = MovableBox("b1", x0 + face_m + 0.2, 1.5, 0.4, 0.4, 0.0, 5.0)
    with _world(boxes=(box,), start=(x0, 1.5, 0.0)) as world:
        assert world.robot is not None
        lidar = scan(world, world.robot.pose(), SENSING)
        on_box = lidar.hit_body == world.box_ids["b1"]
        assert on_box.sum() > 5  # the box is seen either way ...
        assert lidar.ranges_m[on_box].min() == pytest.approx(face_m, abs=CELL)
        # ... but detected only within 2 m
        assert detect_boxes(lidar, world, SENSING) == (["b1"] if detected else [])


def test_detected_boxes_come_nearest_first() -> None:
    boxes = (
        MovableBox("far", 2.5, 1.5, 0.4, 0.4, 0.0, 5.0),
        MovableBox("near", 1.0, 2.3, 0.4, 0.4, 0.0, 5.0),
    )
    with _world(boxes=boxes) as world:
        assert world.robot is not None
        lidar = scan(world, world.robot.pose(), SENSING)
        assert detect_boxes(lidar, world, SENSING) == ["near", "far"]


def test_ray_angles() -> None:
    assert ray_angles(4) == pytest.approx([0.0, np.pi / 2, np.pi, 3 * np.pi / 2])
