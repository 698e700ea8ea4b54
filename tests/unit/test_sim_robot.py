"""The holonomic base: velocity tracking, limits, teleport, arm motion, and the pull gripper."""

from __future__ import annotations

import dataclasses
import math

import pybullet as pb
import pytest

from namo_cli.params import RobotParams, SimParams
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.sim.robot import HolonomicRobot
from namo_cli.sim.world import World

ROBOT = RobotParams()
SIM = SimParams()
DT = SIM.time_step_s
BOX = 0.4  # box side [m]
# robot at x=1.2 facing +x, box face 0.05 m beyond the disc
START = (1.2, 1.0, 0.0)
BOX_X = START[0] + ROBOT.radius_m + 0.05 + BOX / 2


def _world(sim: SimParams = SIM, boxes: bool = True) -> World:
    scene = Scene(
        name="robot",
        kind="custom",
        width_m=5.0,
        height_m=2.0,
        start_region=Rect(0.3, 0.3, 1.0, 1.0),
        goal_region=Rect(4.0, 1.0, 4.7, 1.7),
        boxes=(MovableBox("b1", BOX_X, 1.0, BOX, BOX, 0.0, 5.0),) if boxes else (),
    )
    return World.from_scene(scene, ROBOT, sim, start_pose=START)


def _robot(world: World) -> HolonomicRobot:
    assert world.robot is not None
    return world.robot


def _drive(world: World, vx: float, vy: float, seconds: float) -> None:
    robot = _robot(world)
    for _ in range(round(seconds / DT)):
        robot.command(vx, vy, 0.0)
        world.step()


def test_base_tracks_a_velocity_command_within_the_accel_limit() -> None:
    with _world(boxes=False) as world:
        robot = _robot(world)
        speeds = []
        for _ in range(60):
            robot.command(0.4, 0.0, 0.0)
            world.step()
            speeds.append(robot.velocity()[0])
        # the accel limit: 1 m/s^2 -> +1/60 m/s per step, so 0.4 m/s is reached at 0.4 s
        steps = [b - a for a, b in zip([0.0, *speeds], speeds, strict=False)]
        assert max(steps) <= ROBOT.accel_mps2 * DT + 1e-6
        assert speeds[11] == pytest.approx(12 * ROBOT.accel_mps2 * DT, abs=2e-3)
        assert speeds[-1] == pytest.approx(0.4, abs=1e-3)
        x, y, yaw = robot.pose()
        assert y == pytest.approx(1.0, abs=1e-4)
        assert yaw == pytest.approx(0.0, abs=1e-4)
        # distance = ramp (0.08 m in 0.4 s) + 0.6 s at 0.4 m/s
        assert x - START[0] == pytest.approx(0.08 + 0.24, abs=0.01)


def test_speed_and_yaw_rate_are_capped() -> None:
    with _world(boxes=False) as world:
        robot = _robot(world)
        for _ in range(90):
            sent = robot.command(2.0, 2.0, 10.0)
            world.step()
        vx, vy, wz = robot.velocity()
        assert math.hypot(*sent[:2]) == pytest.approx(ROBOT.speed_mps)
        assert math.hypot(vx, vy) == pytest.approx(ROBOT.speed_mps, abs=1e-3)
        assert vx == pytest.approx(vy, abs=1e-4)  # direction kept
        assert wz == pytest.approx(ROBOT.yaw_rate_radps, abs=1e-3)


def test_reset_controller_continues_from_the_measured_velocity() -> None:
    with _world(boxes=False) as world:
        robot = _robot(world)
        _drive(world, 0.5, 0.0, 1.0)
        robot.reset_controller((0.0, 0.0, 0.0))
        assert robot.command(0.5, 0.0, 0.0)[0] == pytest.approx(ROBOT.accel_mps2 * DT)
        robot.reset_controller()
        assert robot.last_command[0] == pytest.approx(robot.velocity()[0])


def test_teleport_and_ground_clearance() -> None:
    with _world(boxes=False) as world:
        robot = _robot(world)
        robot.teleport(2.0, 1.5, 1.0)
        assert robot.pose() == pytest.approx((2.0, 1.5, 1.0))
        assert robot.velocity() == pytest.approx((0.0, 0.0, 0.0))
        world.step(30)
        link_z = pb.getLinkState(robot.body_id, robot.link, physicsClientId=world.client)[0][2]
        assert link_z == pytest.approx(0.002 + robot.height_m / 2, abs=1e-6)
        contacts = pb.getContactPoints(robot.body_id, world.ground_id, physicsClientId=world.client)
        assert contacts == ()


def test_arm_motion_waits_with_the_base_still() -> None:
    with _world() as world:
        robot = _robot(world)
        t = robot.arm_motion(world.step)
        assert t == pytest.approx(SIM.arm_motion_s)
        assert world.time_s == pytest.approx(SIM.arm_motion_s)
        assert robot.pose() == pytest.approx(START, abs=1e-6)


def test_attached_box_is_dragged_and_stays_on_the_ground() -> None:
    with _world() as world:
        robot, box = _robot(world), world.box_ids["b1"]
        robot.attach(box)
        assert robot.holding == box
        with pytest.raises(RuntimeError):
            robot.attach(box)
        _drive(world, -0.5, 0.0, 1.0)  # ramp 0.25 m in 0.5 s, then 0.25 m
        _drive(world, 0.0, 0.0, 0.5)
        moved_robot = START[0] - robot.pose()[0]
        x, y, yaw = world.box_pose("b1")
        assert moved_robot == pytest.approx(0.5, abs=0.02)
        assert BOX_X - x == pytest.approx(moved_robot, abs=0.01)
        assert y == pytest.approx(1.0, abs=5e-3)
        assert yaw == pytest.approx(0.0, abs=5e-3)
        assert world.box_height("b1") == pytest.approx(BOX / 2, abs=3e-3)

        robot.release()
        assert robot.holding is None
        rest = world.box_pose("b1")
        _drive(world, -0.5, 0.0, 0.8)
        assert world.box_pose("b1") == pytest.approx(rest, abs=2e-3)
        assert robot.pose()[0] < START[0] - 0.7


def test_a_grip_weaker_than_friction_fails_to_drag() -> None:
    # mu m g = 0.5 * 5 kg * 9.81 = 24.5 N > 20 N
    weak = dataclasses.replace(SIM, grip_max_force_n=20.0)
    with _world(weak) as world:
        robot = _robot(world)
        robot.attach(world.box_ids["b1"])
        _drive(world, -0.5, 0.0, 1.5)
        assert START[0] - robot.pose()[0] > 0.5
        assert BOX_X - world.box_pose("b1")[0] < 0.15


def test_teleport_while_holding_carries_the_box() -> None:
    with _world() as world:
        robot = _robot(world)
        robot.attach(world.box_ids["b1"])
        robot.teleport(2.0, 1.0, math.pi / 2)
        x, y, yaw = world.box_pose("b1")
        # the box was 0.5 m ahead along +x; after a quarter turn it is ahead along +y
        assert (x, y, yaw) == pytest.approx((2.0, 1.0 + BOX_X - START[0], math.pi / 2), abs=1e-6)
