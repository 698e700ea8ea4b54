"""Following a path of full poses ``(x, y, yaw)``: the pull, where the box swings with the yaw.

A pull path (:mod:`namo_cli.planning.motion`) mixes translations and turns in place
about the robot's centre. The follower treats it as a polyline in ``(x, y, L yaw)``
space, with ``L`` the lever arm from the robot's centre to the box's centre, so that one
metre along the polyline is one metre of box travel, turning included. A carrot runs
ahead on that polyline; the base is commanded toward it at the cruise speed, with a
proportional correction, and brakes into the last pose within its acceleration limit.

The base cannot turn its velocity at once (``robot.accel_mps2``), so at cruise speed it
overshoots a right-angle corner by about 8 cm, and a long carrot cuts one: either can
catch a box on the jamb of the doorway it is pulled out of, where the pull planner kept 3
cm. The follower therefore slows into corners (:func:`corner_speed_profile`): the speed at
a turn of the path is the one at which the base's overshoot stays within
``sim.pull_corner_deviation_m``, reached by braking within the acceleration limit. A turn
is measured over ``CORNER_WINDOW_M`` each side, so the lattice's 45-degree zigzag along a
straight diagonal pull is not taken for a corner.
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
CORNER_WINDOW_M = 0.1
"""A turn of the path is measured between the directions this far back and ahead [m]."""
_PROFILE_STEP_M = 0.0125


def corner_speed_profile(
    pts: np.ndarray, cruise_mps: float, brake_mps2: float, deviation_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """The fastest speed along a path at which the base still follows its turns.

    At a turn by ``theta`` taken at speed ``v``, a base whose velocity vector changes by
    at most ``a`` per second drifts off the path by at most ``v**2 (1 - cos theta) / (2 a)``
    (the overshoot of braking the velocity component the turn removes); the speed at the
    turn is capped so that this stays within ``deviation_m``, and every point before it
    is capped so that the base can brake to it.

    Args:
        pts: ``(N, D)`` path points (the follower's ``(x, y, L yaw)``) [m].
        cruise_mps: Cruise speed [m/s].
        brake_mps2: Braking deceleration [m/s^2].
        deviation_m: Largest drift off the path allowed at a turn [m].

    Returns:
        ``(s, v)``: ``(M,)`` arc lengths [m] and ``(M,)`` speed caps [m/s] at them.
    """
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    s = np.arange(0.0, total + _PROFILE_STEP_M, _PROFILE_STEP_M)
    s[-1] = min(s[-1], total)
    dims = [np.interp(s, cum, pts[:, d]) for d in range(pts.shape[1])]
    at = np.column_stack(dims)
    back = np.column_stack(
        [np.interp(s - CORNER_WINDOW_M, cum, pts[:, d]) for d in range(pts.shape[1])]
    )
    fwd = np.column_stack(
        [np.interp(s + CORNER_WINDOW_M, cum, pts[:, d]) for d in range(pts.shape[1])]
    )
    u, w = at - back, fwd - at
    nu, nw = np.linalg.norm(u, axis=1), np.linalg.norm(w, axis=1)
    ok = (nu > 1e-9) & (nw > 1e-9)
    cos = np.ones_like(s)
    cos[ok] = np.clip((u[ok] * w[ok]).sum(axis=1) / (nu[ok] * nw[ok]), -1.0, 1.0)
    with np.errstate(divide="ignore"):
        v = np.sqrt(2.0 * brake_mps2 * deviation_m / np.maximum(1.0 - cos, 1e-12))
    v = np.minimum(v, cruise_mps)
    # Backward pass: every point can brake to the caps ahead of it.
    for k in range(len(s) - 2, -1, -1):
        v[k] = min(v[k], math.sqrt(v[k + 1] ** 2 + 2.0 * brake_mps2 * (s[k + 1] - s[k])))
    return s, v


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
        sim_params: The pull's lookahead.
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
    profile_s, profile_v = corner_speed_profile(
        pts, cruise, brake, sim_params.pull_corner_deviation_m
    )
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
        speed = min(
            cruise,
            math.sqrt(2.0 * brake * max(left, 0.0)) + 0.02,
            float(np.interp(s_along, profile_s, profile_v)) + 0.02,
        )
        vel = error / dist * speed if dist > 1e-9 else np.zeros(3)
        vel += _KP * (point_at(s_along) - here) * 0.5
        vx, vy = float(vel[0]), float(vel[1])
        wz = float(vel[2] / lever)
        wz = max(-robot_params.yaw_rate_radps, min(robot_params.yaw_rate_radps, wz))
        robot.command(vx, vy, wz)
        world.step()
        if on_step is not None:
            on_step(world)
