"""Following a path of full poses ``(x, y, yaw)``: the pull, where the box swings with the yaw.

A pull path (:mod:`namo_cli.planning.motion`) mixes translations and turns in place
about the robot's centre. The follower treats it as a polyline in ``(x, y, L yaw)``
space, with ``L`` the lever arm from the robot's centre to the box's centre, so that one
metre along the polyline is one metre of box travel, turning included. A carrot runs
ahead on that polyline; the base is commanded toward it at the cruise speed, with a
proportional correction, and brakes into the last pose within its acceleration limit.

The carrot is short (``sim.pull_lookahead_m``, 0.1 m): a pull leaves a doorway with the
few cm of clearance its planner kept, and a 0.3 m carrot cut the corner of the pull's
staircase by 3-9 cm and caught the box on the jamb (7 of 55 pulls on the development
layouts doorways_s9_000-049 ended more than 0.1 m off their stock pose, 5 re-blocking the
door; with 0.1 m, none). The price is the outward overshoot of a right-angle corner at
cruise speed (about 8 cm), which keeps clear of the jamb the corner turns round.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from namo_cli.params import RobotParams, SimParams
from namo_cli.sim.follower import FollowResult
from namo_cli.sim.robot import HolonomicRobot, wrap_angle
from namo_cli.sim.world import World

_KP = 2.0
"""Proportional gain pulling the base onto the carrot [1/s]."""
_YAW_TOLERANCE_RAD = 0.05


def _unwrap(poses: np.ndarray) -> np.ndarray:
    out = np.array(poses, dtype=float)
    out[:, 2] = np.unwrap(out[:, 2])
    return out


def follow_pose_path(
    world: World,
    robot: HolonomicRobot,
    poses: np.ndarray,
    lever_m: float,
    robot_params: RobotParams,
    sim_params: SimParams,
    *,
    budget_s: float,
    tolerance_m: float = 0.02,
    stuck_s: float = 4.0,
    on_step: Callable[[World], None] | None = None,
) -> FollowResult:
    """Drive the robot through ``(N, 3)`` poses ``(x [m], y [m], yaw [rad])``.

    Args:
        world: The world to step.
        robot: The robot (usually holding a box).
        poses: The pose path; the first pose is where the robot is.
        lever_m: Robot-centre-to-box-centre distance [m], which weighs the yaw.
        robot_params: Cruise speed, acceleration and yaw-rate limits.
        sim_params: The pull's lookahead (``pull_lookahead_m``).
        budget_s: Simulated time allowed [s].
        tolerance_m: End within this distance of the last pose [m]: tighter than path
            following's goal tolerance, since it sets where the box is put down.
        stuck_s: Fail when the remaining distance has not shrunk for this long [s].
        on_step: Called after every physics step (e.g. to log the trajectory).

    Returns:
        How it ended (``reached``, or ``budget`` / ``stuck``) and the time spent.
    """
    path = _unwrap(poses)
    lever = max(lever_m, 0.1)
    pts = np.column_stack([path[:, 0], path[:, 1], lever * path[:, 2]])
    seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = float(cum[-1])
    cruise = robot_params.speed_mps
    brake = 0.8 * robot_params.accel_mps2
    look = sim_params.pull_lookahead_m
    tol = tolerance_m
    t0 = world.time_s
    held0 = world.held_s  # time held back for people is waiting, not being stuck
    # The robot reports a wrapped yaw; follow it on the path's (unwrapped) branch.
    yaw_u = float(path[0, 2])
    s_along = 0.0
    best_left, best_t = math.inf, 0.0

    def point_at(s: float) -> np.ndarray:
        k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg_len) - 1))
        if seg_len.size == 0 or seg_len[k] <= 0:
            return pts[min(k + 1, len(pts) - 1)]
        frac = (s - cum[k]) / seg_len[k]
        return pts[k] + np.clip(frac, 0.0, 1.0) * (pts[k + 1] - pts[k])

    while True:
        x, y, yaw = robot.pose()
        yaw_u = yaw + 2.0 * math.pi * round((yaw_u - yaw) / (2.0 * math.pi))
        here = np.array([x, y, lever * yaw_u])
        # Progress: the closest point of the path ahead of the last projection.
        ahead = np.linspace(s_along, min(s_along + look + 0.3, total), 25)
        cand = np.array([point_at(s) for s in ahead])
        s_along = float(ahead[int(np.argmin(np.linalg.norm(cand - here, axis=1)))])
        end = pts[-1]
        left_xy = math.hypot(end[0] - x, end[1] - y)
        left_yaw = abs(wrap_angle(path[-1, 2] - yaw_u))
        elapsed = world.time_s - t0
        if left_xy <= tol and left_yaw <= _YAW_TOLERANCE_RAD:
            robot.stop()
            return FollowResult(True, "reached", elapsed, (x, y))
        left = (total - s_along) + left_xy + lever * left_yaw
        moving = elapsed - (world.held_s - held0)
        if left < best_left - 0.01:
            best_left, best_t = left, moving
        if moving - best_t > stuck_s:
            robot.stop()
            return FollowResult(False, "stuck", elapsed, (x, y))
        if elapsed > budget_s:
            robot.stop()
            return FollowResult(False, "budget", elapsed, (x, y))
        carrot = point_at(s_along + look)
        error = carrot - here
        dist = float(np.linalg.norm(error))
        speed = min(cruise, math.sqrt(2.0 * brake * max(left, 0.0)) + 0.02)
        vel = error / dist * speed if dist > 1e-9 else np.zeros(3)
        vel += _KP * (point_at(s_along) - here) * 0.5
        vx, vy = float(vel[0]), float(vel[1])
        wz = float(vel[2] / lever)
        wz = max(-robot_params.yaw_rate_radps, min(robot_params.yaw_rate_radps, wz))
        robot.command(vx, vy, wz)
        world.step()
        if on_step is not None:
            on_step(world)
