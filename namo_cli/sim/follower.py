"""PID path follower for the holonomic base (paper III-D: "the robot follows the trajectory
through a PID controller").

Each physics step the follower projects the robot on the path (searching forward from
its last projection, so a path that passes near itself is not short-cut), puts a carrot
``sim.lookahead_m`` further along, and commands a world-frame velocity: cruise speed
towards the carrot, plus a PID correction along the path normal on the signed
cross-track error. The speed is capped by ``sqrt(2 a d)`` with ``d`` the distance left,
so the base brakes into the last point within its acceleration limit. It ends when the
robot is within ``sim.goal_tolerance_m`` of the last point, and then brakes to rest.

The yaw is held fixed at its value when following starts: a holonomic base can pull a
box backwards or sideways, so the gripper keeps its grasp geometry without turning.

A ``monitor`` is called every ``monitor_period_s`` of simulated time (the episode scans
the lidar there); returning True stops the robot (reason ``"monitor"``). Following
fails on the time budget (``"budget"``) or when the robot makes no progress for
``stuck_s`` (``"stuck"``), e.g. pushed against a wall or holding a box that is blocked.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from namo_cli.params import RobotParams, SimParams
from namo_cli.sim.robot import HolonomicRobot, wrap_angle
from namo_cli.sim.world import World

_YAW_GAIN = 2.0
"""Proportional gain holding the yaw [1/s]."""
_BRAKE_FRACTION = 0.8
"""Share of the acceleration limit the end-of-path speed profile plans to brake with."""
_REST_SPEED_MPS = 0.01
"""The base counts as at rest below this speed [m/s]."""


@dataclass(frozen=True)
class FollowResult:
    """How following a path ended.

    Attributes:
        reached: The robot stopped within ``sim.goal_tolerance_m`` of the last point.
        reason: ``"reached"``, ``"monitor"``, ``"budget"`` or ``"stuck"``.
        time_s: Simulated time spent, braking included [s].
        final_xy: Where the robot came to rest ``(x [m], y [m])``.
        max_cross_track_m: Largest distance from the path while following [m].
    """

    reached: bool
    reason: str
    time_s: float
    final_xy: tuple[float, float]
    max_cross_track_m: float = 0.0


class Polyline:
    """A path as segments with arc length, for projection and carrot lookup.

    Consecutive duplicates and collinear interior points (A* paths are long runs of
    grid steps) are dropped, which keeps the per-step projection short.
    """

    def __init__(self, path_xy: np.ndarray) -> None:
        """Args: path_xy: ``(N, 2)`` waypoints [m], N >= 1."""
        pts = np.asarray(path_xy, dtype=np.float64).reshape(-1, 2)
        if len(pts) == 0:
            raise ValueError("a path needs at least one point")
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.any(np.abs(np.diff(pts, axis=0)) > 1e-9, axis=1)
        pts = pts[keep]
        if len(pts) > 2:
            d = np.diff(pts, axis=0)
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            turn = np.abs(d[1:, 0] * d[:-1, 1] - d[1:, 1] * d[:-1, 0]) > 1e-6
            turn |= np.einsum("ij,ij->i", d[1:], d[:-1]) < 0  # U-turns are not collinear
            pts = pts[np.concatenate(([True], turn, [True]))]
        self.points: list[tuple[float, float]] = [(float(x), float(y)) for x, y in pts]
        self.cum: list[float] = [0.0]
        for (x0, y0), (x1, y1) in zip(self.points, self.points[1:], strict=False):
            self.cum.append(self.cum[-1] + math.hypot(x1 - x0, y1 - y0))
        self.length_m = self.cum[-1]

    @property
    def end(self) -> tuple[float, float]:
        return self.points[-1]

    def project(
        self, x: float, y: float, seg_from: int, s_from: float, window_m: float
    ) -> tuple[float, int, float, float, float]:
        """Closest point on the segments from ``seg_from`` that start before ``s_from + window_m``.

        Args:
            x, y: The robot [m].
            seg_from: Segment of the last projection.
            s_from: Arc length of the last projection [m].
            window_m: How far ahead of it to search [m].

        Returns:
            ``(s, segment, signed cross-track [m] (left of the path > 0), tx, ty)``
            with ``(tx, ty)`` the unit tangent of that segment.
        """
        best = (math.inf, 0.0, seg_from, 0.0, 1.0, 0.0)
        n_seg = len(self.points) - 1
        limit = s_from + window_m
        i = seg_from
        while i < n_seg and (i == seg_from or self.cum[i] <= limit):
            (x0, y0), (x1, y1) = self.points[i], self.points[i + 1]
            sl = self.cum[i + 1] - self.cum[i]
            tx, ty = (x1 - x0) / sl, (y1 - y0) / sl
            u = min(max((x - x0) * tx + (y - y0) * ty, 0.0), sl)
            px, py = x0 + u * tx, y0 + u * ty
            d2 = (x - px) ** 2 + (y - py) ** 2
            if d2 < best[0]:
                cross = tx * (y - y0) - ty * (x - x0)
                best = (d2, self.cum[i] + u, i, cross, tx, ty)
            i += 1
        if n_seg == 0:
            return (0.0, 0, 0.0, 1.0, 0.0)
        return best[1], best[2], best[3], best[4], best[5]

    def point_at(self, s: float, seg_hint: int = 0) -> tuple[float, float]:
        """The point at arc length ``s`` [m] (clamped to the path)."""
        if s >= self.length_m:
            return self.points[-1]
        i = max(0, min(seg_hint, len(self.points) - 2))
        while i < len(self.points) - 2 and self.cum[i + 1] < s:
            i += 1
        (x0, y0), (x1, y1) = self.points[i], self.points[i + 1]
        sl = self.cum[i + 1] - self.cum[i]
        u = (max(s, self.cum[i]) - self.cum[i]) / sl if sl > 0 else 0.0
        return (x0 + u * (x1 - x0), y0 + u * (y1 - y0))


def follow_path(
    world: World,
    robot: HolonomicRobot,
    path_xy: np.ndarray,
    robot_params: RobotParams,
    sim_params: SimParams,
    *,
    monitor: Callable[[World], bool] | None = None,
    monitor_period_s: float = 0.1,
    budget_s: float | None = None,
    stuck_s: float = 3.0,
    stuck_progress_m: float = 0.02,
) -> FollowResult:
    """Drive the robot along ``path_xy`` and stop at its last point.

    Args:
        world: The world to step.
        robot: The robot to drive (a held box is dragged along).
        path_xy: ``(N, 2)`` waypoints [m]; the first need not be the robot's position.
        robot_params: Cruise speed and acceleration limit.
        sim_params: Gains ``follower_kp/ki/kd``, ``lookahead_m``, ``goal_tolerance_m``.
        monitor: Called with the world every ``monitor_period_s`` of simulated time;
            True stops the robot.
        monitor_period_s: Monitor period [s] (0.1 s = a 10 Hz lidar).
        budget_s: Simulated time allowed for this call [s];
            ``sim_params.episode_budget_s`` when None.
        stuck_s: Fail when the distance left has not shrunk by ``stuck_progress_m`` for
            this long [s].
        stuck_progress_m: Progress that counts [m].

    Returns:
        How it ended, the time spent and where the robot rests.
    """
    path = Polyline(path_xy)
    dt = sim_params.time_step_s
    budget = sim_params.episode_budget_s if budget_s is None else budget_s
    cruise = robot_params.speed_mps
    brake = _BRAKE_FRACTION * robot_params.accel_mps2
    look = sim_params.lookahead_m
    tol = sim_params.goal_tolerance_m
    kp, ki, kd = sim_params.follower_kp, sim_params.follower_ki, sim_params.follower_kd
    gx, gy = path.end
    # the window must reach past the carrot, or a fast robot could outrun its projection
    window = look + 2.0 * cruise * dt + 0.5

    t0 = world.time_s
    held0 = world.held_s  # time held back for people is waiting, not being stuck
    next_monitor = monitor_period_s
    yaw0 = robot.pose()[2]
    seg, s = 0, 0.0
    integral = 0.0
    prev_err: float | None = None
    best_left = math.inf
    best_left_t = 0.0
    max_cross = 0.0
    reason = "budget"
    steps = 0
    while True:
        elapsed = steps * dt
        x, y, yaw, _, _, _ = robot.state()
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
        moving = elapsed - (world.held_s - held0)
        if left < best_left - stuck_progress_m:
            best_left, best_left_t = left, moving
        elif moving - best_left_t >= stuck_s:
            reason = "stuck"
            break
        if elapsed >= budget:
            reason = "budget"
            break

        if path.length_m - s <= look:
            # the carrot is the last point: aim straight at it, no cross-track term
            cx, cy = gx - x, gy - y
            norm = dist_goal
            corr = 0.0
            integral, prev_err = 0.0, None
        else:
            px, py = path.point_at(s + look, seg)
            cx, cy = px - x, py - y
            norm = math.hypot(cx, cy)
            integral += err * dt
            deriv = 0.0 if prev_err is None else (err - prev_err) / dt
            prev_err = err
            corr = kp * err + ki * integral + kd * deriv
        speed = min(cruise, math.sqrt(2.0 * brake * left))
        vx, vy = (speed * cx / norm, speed * cy / norm) if norm > 1e-9 else (0.0, 0.0)
        # the tangent's left normal is (-ty, tx); a positive error (left) pushes right
        vx += corr * ty
        vy -= corr * tx
        robot.command(vx, vy, -_YAW_GAIN * wrap_angle(yaw - yaw0))
        world.step()
        steps += 1

    steps += _brake_to_rest(world, robot)
    x, y, _ = robot.pose()
    if reason == "reached" and math.hypot(gx - x, gy - y) > tol:
        # braking overshot the tolerance: come back (rare; a short second approach)
        rest = follow_path(
            world,
            robot,
            np.array([[gx, gy]]),
            robot_params,
            sim_params,
            monitor=None,
            budget_s=max(budget - steps * dt, 0.0),
            stuck_s=stuck_s,
        )
        return FollowResult(
            rest.reached,
            rest.reason,
            world.time_s - t0,
            rest.final_xy,
            max(max_cross, rest.max_cross_track_m),
        )
    return FollowResult(reason == "reached", reason, world.time_s - t0, (x, y), max_cross)


def _brake_to_rest(world: World, robot: HolonomicRobot, max_s: float = 3.0) -> int:
    """Command zero velocity through the limiter until the base is still; returns steps."""
    dt = world.sim.time_step_s
    steps = 0
    while steps * dt < max_s:
        vx, vy, _ = robot.velocity()
        lx, ly, _ = robot.last_command
        if math.hypot(vx, vy) < _REST_SPEED_MPS and math.hypot(lx, ly) < _REST_SPEED_MPS:
            break
        robot.command(0.0, 0.0, 0.0)
        world.step()
        steps += 1
    robot.stop()
    return steps
