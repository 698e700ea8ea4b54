"""Driving the differential-drive base among people: the dynamic window steers, the guard stays.

The realistic tier follows paths with :func:`~namo_cli.sim.drive.drive_path` and leaves
people to the robot's motion guard (:class:`~namo_cli.people.pedestrians.Pedestrians`),
which only slows or stops the base in front of them: in a busy scene it waits and never
steps aside. :func:`drive_path_among_people` is the realistic tier's counterpart of
:func:`~namo_cli.people.dwa_follow.follow_path_among_people`: every control period it asks
the holonomic dynamic window (:func:`~namo_cli.people.local_planner.local_velocity`) for
the velocity it would like, on the robot's *estimated* pose
(:meth:`~namo_cli.sim.noise.Perception.pose`), and turns it into a unicycle command:

* heading error ``e = angle(v_des) - yaw``;
* ``omega = clip(k_omega e, +-yaw_rate_radps)``;
* ``v = |v_des| max(0, cos e)``, and ``v = 0`` (turn in place) while ``|e|`` is above
  :data:`~namo_cli.sim.carrot.TURN_IN_PLACE_RAD` until it is below
  :data:`~namo_cli.sim.carrot.TURN_DONE_RAD` (the hysteresis of ``drive_path``).

The window is seeded with the base's velocity along its heading, so what the planner
thinks reachable is what the base does. The planner's rules are those of
``follow_path_among_people``: no backing off along the path while a person is in view
and the path's end is more than the planner's lookahead away; when the path is out of
straight reach (``path_visible`` False) the plain follower's carrot-plus-PID velocity is
the one to steer to. The guard stays installed as the hard safety layer (it only scales
the command down or, after ``people.yield_after_s``, backs the base away along its
heading; it never moves the base sideways).

Ending: as ``drive_path`` (reasons ``"reached"``, ``"monitor"``, ``"budget"``,
``"stuck"``; within ``sim.goal_tolerance_m`` of the last point, estimated; braking with
:func:`~namo_cli.sim.drive.brake`). Time the guard held the base back
(:attr:`World.held_s`) and time the planner waits for a person is waiting, not being
stuck: the stuck timer skips both.

Measured (realistic noise on, 1/60 s steps; ``/work/t15p/dd_try.py`` of issue 15): one
person head-on in a 1.2 / 1.4 / 1.6 m corridor, robot 1.0 -> 9.2 m: reached in 28.5 /
26.9 / 21.4 s with no contact (``drive_path``: not within 120 s / not within 120 s /
19.4 s, the person giving up); no people: 8 m straight 16.92 s (``drive_path`` 16.93 s),
an L path 21.67 s (21.65 s). In the busy Table III scenes B and C (``/work/t15p/dd_*``)
it cuts the time held back by the guard several-fold but does not yet pay for itself:
more wall contacts and no more successes (see the issue 15 report).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from namo_cli.geometry.grid import GridSpec
from namo_cli.params import RealisticParams, RobotParams, SimParams
from namo_cli.people.dwa_follow import (
    MAX_SEGMENT_M,
    STAND_MPS,
    DwaFollowConfig,
    PlainCommand,
    densify,
    planner_config,
    window_target,
)
from namo_cli.people.local_planner import local_velocity, static_clearance
from namo_cli.people.pedestrians import Pedestrians
from namo_cli.sim.carrot import TURN_DONE_RAD, TURN_IN_PLACE_RAD
from namo_cli.sim.diffdrive import DiffDriveRobot
from namo_cli.sim.drive import brake
from namo_cli.sim.follower import FollowResult, Polyline
from namo_cli.sim.noise import Perception
from namo_cli.sim.robot import wrap_angle
from namo_cli.sim.world import World


@dataclass(frozen=True)
class DwaDriveConfig:
    """What the differential-drive conversion adds to the dynamic window's settings.

    Attributes:
        heading_gain: ``k_omega``, yaw-rate gain on the heading error [1/s] (as
            ``drive_path``).
        turn_in_place_rad: Heading error above which the base stops and turns [rad].
        turn_done_rad: Heading error below which a turn in place hands back [rad].
        radius_margin_m: Added to the base's radius in the planner [m]: the pose it
            plans on is an estimate, and the base sweeps arcs the holonomic window does
            not predict, so a disc of exactly the base's radius scrapes walls.
        window: The dynamic window's own settings (control period, margins, the
            no-backing-off rule).
    """

    heading_gain: float = 3.0
    turn_in_place_rad: float = TURN_IN_PLACE_RAD
    turn_done_rad: float = TURN_DONE_RAD
    radius_margin_m: float = 0.0
    window: DwaFollowConfig = field(default_factory=DwaFollowConfig)


def base_robot_params(base: RealisticParams) -> RobotParams:
    """The realistic base's disc and limits as robot parameters (the planner's model)."""
    return RobotParams(
        radius_m=base.radius_m,
        speed_mps=base.speed_mps,
        accel_mps2=base.accel_mps2,
        yaw_rate_radps=base.yaw_rate_radps,
    )


def unicycle_command(
    v_des: np.ndarray,
    yaw_rad: float,
    base: RealisticParams,
    turning: bool,
    config: DwaDriveConfig = DwaDriveConfig(),
) -> tuple[float, float, bool]:
    """A holonomic velocity ``(2,)`` [m/s] as ``(v [m/s], omega [rad/s], turning)``.

    Args:
        v_des: The desired world velocity.
        yaw_rad: The (estimated) heading.
        base: Speed and yaw-rate limits.
        turning: Whether the base was turning in place (the hysteresis state).
        config: Gain and turn thresholds.
    """
    speed = float(math.hypot(v_des[0], v_des[1]))
    if speed < STAND_MPS:
        return 0.0, 0.0, False
    e = wrap_angle(math.atan2(v_des[1], v_des[0]) - yaw_rad)
    if abs(e) > config.turn_in_place_rad:
        turning = True
    elif abs(e) < config.turn_done_rad:
        turning = False
    limit = base.yaw_rate_radps
    omega = min(max(config.heading_gain * e, -limit), limit)
    v = 0.0 if turning else min(speed, base.speed_mps) * max(math.cos(e), 0.0)
    return v, omega, turning


def drive_path_among_people(
    world: World,
    robot: DiffDriveRobot,
    perception: Perception,
    path_xy: np.ndarray,
    base: RealisticParams,
    sim: SimParams,
    people: Pedestrians,
    *,
    static: np.ndarray,
    spec: GridSpec,
    budget_s: float,
    monitor: Callable[[World], bool] | None = None,
    monitor_period_s: float = 0.1,
    stuck_s: float = 6.0,
    config: DwaDriveConfig = DwaDriveConfig(),
) -> FollowResult:
    """Drive along ``path_xy`` ``(N, 2)`` [m] among people and stop at its last point.

    Args:
        world: The world to step (``people`` installed in it).
        robot: Its differential-drive base (the motion guard stays on).
        perception: The robot's estimate (the pose it steers on).
        path_xy: Waypoints [m]; the first need not be the robot's position.
        base: Speed, acceleration and yaw-rate limits, radius.
        sim: Time step, ``goal_tolerance_m``, the plain follower's lookahead and gains.
        people: The world's pedestrians (the crowd may be empty).
        static: ``(H, W) bool`` obstacles the planner keeps clear of
            (:meth:`Pedestrians.obstacles`).
        spec: The grid of ``static``.
        budget_s: Simulated time allowed [s].
        monitor: Called every ``monitor_period_s``; True stops the robot (``monitor``).
        monitor_period_s: The monitor's period [s].
        stuck_s: Fail when the distance left has not shrunk by 2 cm for this long [s],
            not counting time held back or waiting for people.
        config: The conversion's and the window's settings.

    Returns:
        How it ended, the time spent, where the robot rests (estimated) and the largest
        cross-track distance (as ``drive_path``).
    """
    rp = base_robot_params(base)
    cfg = planner_config(
        dataclasses.replace(rp, radius_m=rp.radius_m + config.radius_margin_m),
        sim, people.params, config.window,
    )  # fmt: skip
    clear = static_clearance(static, spec)
    retreat = config.window.max_retreat_mps
    path = Polyline(path_xy)
    points = densify(np.array(path.points, dtype=np.float64), MAX_SEGMENT_M)
    plain = PlainCommand(path, rp, sim)
    dt = sim.time_step_s
    period_steps = max(1, round(cfg.control_period_s / dt))
    tol = sim.goal_tolerance_m
    gx, gy = path.end
    window = sim.lookahead_m + cfg.lookahead_m + 2.0 * base.speed_mps + 0.5

    t0 = world.time_s
    next_monitor = monitor_period_s
    seg, s, index, steps = 0, 0.0, 0, 0
    excused = 0.0  # time held back or waiting for people [s]
    best_left, best_t = math.inf, 0.0
    max_cross = 0.0
    target = np.zeros(2)
    use_plain = waiting = turning = False
    reason = "budget"
    while True:
        elapsed = world.time_s - t0
        x, y, yaw = perception.pose(world)
        s, seg, err, tx, ty = path.project(x, y, seg, s, window)
        max_cross = max(max_cross, abs(err))
        dist_goal = math.hypot(gx - x, gy - y)
        left = max(path.length_m - s, dist_goal)
        if dist_goal <= tol:
            reason = "reached"
            break
        if monitor is not None and elapsed + 1e-9 >= next_monitor:
            next_monitor += monitor_period_s
            if monitor(world):
                reason = "monitor"
                break
        moving = elapsed - excused
        if left < best_left - 0.02:
            best_left, best_t = left, moving
        elif moving - best_t >= stuck_s:
            reason = "stuck"
            break
        if elapsed >= budget_s:
            break

        if steps % period_steps == 0:
            crowd = people.crowd
            # The window is reachable from what the base does: its speed along its heading.
            v_now = robot.vw[0] * np.array([math.cos(yaw), math.sin(yaw)])
            command = local_velocity(
                np.array([x, y]), v_now, points, clear, spec,
                crowd.positions, crowd.velocities, crowd.radii, cfg, index,
            )  # fmt: skip
            index = command.path_index
            if use_plain and command.path_visible:
                plain.reset()
            use_plain = not command.path_visible
            target, waiting = window_target(command, (tx, ty), path.length_m - s, cfg, retreat)
        v_des = np.array(plain(x, y, s, seg, err, tx, ty)) if use_plain else target
        v, omega, turning = unicycle_command(v_des, yaw, base, turning, config)
        held = world.held_s
        robot.drive(v, omega)
        world.step()
        steps += 1
        if waiting or world.held_s > held:
            excused += dt
    brake(world, robot)
    x, y, _ = perception.pose(world)
    return FollowResult(reason == "reached", reason, world.time_s - t0, (x, y), max_cross)
