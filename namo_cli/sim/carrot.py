"""The differential drive's path-following law, and its noise-free rollout.

:class:`CarrotLaw` is the control law of :func:`~namo_cli.sim.drive.drive_path`, apart
from the simulator: given the pose the robot believes it has, it returns the command
``(v [m/s], omega [rad/s])``. The heading is steered toward a carrot
``sim.lookahead_m`` ahead on the path, with the simple tier's PID cross-track correction
folded into the aim; when the aim is more than :data:`TURN_IN_PLACE_RAD` off the heading
the base stops and turns in place until it is within :data:`TURN_DONE_RAD` (a
hysteresis); it brakes into the last point within its acceleration limit and slows by
the cosine of the aim error.

:func:`rollout_time_s` runs the same law on the unicycle kinematics with the base's
limits (:func:`~namo_cli.sim.diffdrive.limit_command`) and no noise: the time
``drive_path`` takes on that path with exact perception and no command noise, to the
physics step (``tests/unit/test_drive_rollout.py`` compares the two). It is the
realistic tier's traverse time (the bypass and rest-of-the-way terms of eq. 4-5): the
law and the estimate cannot drift apart, because they are one piece of code.
"""

from __future__ import annotations

import math

import numpy as np

from namo_cli.params import RealisticParams, SimParams
from namo_cli.sim.diffdrive import limit_command
from namo_cli.sim.follower import Polyline
from namo_cli.sim.robot import wrap_angle

TURN_IN_PLACE_RAD = 0.8
"""Aim error above which the base stops and turns in place [rad]."""
TURN_DONE_RAD = 0.25
"""Aim error below which a turn in place hands back to driving [rad]."""
HEADING_GAIN = 3.0
"""Yaw-rate gain on the aim error [1/s]."""
BRAKE_FRACTION = 0.8
"""Share of the base's acceleration the law brakes into the goal with."""
REST_MPS = 0.01
"""Speeds (and yaw rates [rad/s]) below this count as standing still."""
BRAKE_MAX_S = 3.0
"""Longest ramp to standstill [s]."""


class CarrotLaw:
    """The command of :func:`~namo_cli.sim.drive.drive_path` from the believed pose.

    Call :meth:`track` with the position first (it projects onto the path and says
    whether the end is reached), then :meth:`command` with the full pose.

    Attributes:
        path: The path as a polyline.
        err: Signed cross-track error of the last :meth:`track` [m] (left > 0).
    """

    def __init__(
        self,
        path_xy: np.ndarray,
        base: RealisticParams,
        sim: SimParams,
        *,
        tolerance_m: float | None = None,
        reverse: bool = False,
        along_track: bool = False,
    ) -> None:
        """Args:
        path_xy: ``(N, 2)`` waypoints [m].
        base: Speed and acceleration limits.
        sim: ``lookahead_m``, PID gains, ``goal_tolerance_m``, ``time_step_s``.
        tolerance_m: End within this distance of the last point [m] (default
            ``sim.goal_tolerance_m``).
        reverse: Drive backwards (the heading points away from the motion).
        along_track: End on the distance left along the path, aiming past the end along
            the last segment (see ``drive_path``).
        """
        self.path = Polyline(path_xy)
        self.dt = sim.time_step_s
        self.tol = sim.goal_tolerance_m if tolerance_m is None else tolerance_m
        self.cruise = base.speed_mps
        self.brake_a = BRAKE_FRACTION * base.accel_mps2
        self.look = sim.lookahead_m
        self.kp, self.ki, self.kd = sim.follower_kp, sim.follower_ki, sim.follower_kd
        self.gx, self.gy = self.path.end
        self.window = self.look + 2.0 * self.cruise * self.dt + 0.5
        self.reverse, self.along_track = reverse, along_track
        self.sign = -1.0 if reverse else 1.0
        self.seg, self.s = 0, 0.0
        self.integral, self.prev_err = 0.0, None
        self.turning = False
        self.err, self.tx, self.ty, self.left = 0.0, 1.0, 0.0, math.inf

    def track(self, x: float, y: float) -> tuple[float, bool]:
        """Project ``(x, y)`` [m] on the path: ``(distance left [m], end reached)``."""
        self.s, self.seg, self.err, self.tx, self.ty = self.path.project(
            x, y, self.seg, self.s, self.window
        )
        dist_goal = math.hypot(self.gx - x, self.gy - y)
        self.left = max(self.path.length_m - self.s, dist_goal)
        to_end = self.path.length_m - self.s if self.along_track else dist_goal
        return self.left, to_end <= self.tol

    def command(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        """The command ``(v [m/s], signed; omega [rad/s])`` at pose ``(x, y, yaw)``,
        after :meth:`track` at ``(x, y)``."""
        path, look, left = self.path, self.look, self.left
        tx, ty = self.tx, self.ty
        if self.along_track and path.length_m - self.s <= look:
            # Aim past the end on the last segment's line: the heading holds.
            ex = self.gx + (look - (path.length_m - self.s)) * tx
            ey = self.gy + (look - (path.length_m - self.s)) * ty
            cx, cy = ex - x, ey - y
            self.integral, self.prev_err = 0.0, None
            corr = self.kp * self.err
            left = path.length_m - self.s
        elif path.length_m - self.s <= look:
            cx, cy = self.gx - x, self.gy - y
            self.integral, self.prev_err = 0.0, None
            corr = 0.0
        else:
            px, py = path.point_at(self.s + look, self.seg)
            cx, cy = px - x, py - y
            self.integral += self.err * self.dt
            deriv = 0.0 if self.prev_err is None else (self.err - self.prev_err) / self.dt
            self.prev_err = self.err
            corr = self.kp * self.err + self.ki * self.integral + self.kd * deriv
        norm = math.hypot(cx, cy)
        if norm > 1e-9:
            cx, cy = cx / norm, cy / norm
        # The simple tier's correction along the path normal, folded into the aim.
        cruise = max(self.cruise, 1e-6)
        ax, ay = cx + corr * ty / cruise, cy - corr * tx / cruise
        heading = yaw + (math.pi if self.reverse else 0.0)
        alpha = wrap_angle(math.atan2(ay, ax) - heading)
        if abs(alpha) > TURN_IN_PLACE_RAD:
            self.turning = True
        elif abs(alpha) < TURN_DONE_RAD:
            self.turning = False
        if self.turning:
            v = 0.0
        else:
            v = min(self.cruise, math.sqrt(2.0 * self.brake_a * left)) * max(math.cos(alpha), 0.0)
        return self.sign * v, HEADING_GAIN * alpha


def rollout_time_s(
    path_xy: np.ndarray,
    yaw_rad: float,
    base: RealisticParams,
    sim: SimParams,
    *,
    start_xy_m: tuple[float, float] | None = None,
    budget_s: float | None = None,
) -> float:
    """Time to follow ``(N, 2)`` path [m] from standstill at heading ``yaw_rad`` [rad],
    braking to a stop at its end, by :class:`CarrotLaw` on the noise-free unicycle [s].

    Args:
        path_xy: Waypoints [m].
        yaw_rad: Heading at the start [rad].
        base: Limits, turning efficiency.
        sim: The follower's parameters and the physics step.
        start_xy_m: Where the robot stands [m] (default: the path's first point).
        budget_s: Stop the rollout here [s] (default: 4x length / speed + 60 s; a law
            that has not arrived by then never will).
    """
    law = CarrotLaw(path_xy, base, sim)
    dt = sim.time_step_s
    x, y = law.path.points[0] if start_xy_m is None else start_xy_m
    yaw = yaw_rad
    limit_s = 4.0 * law.path.length_m / max(base.speed_mps, 1e-6) + 60.0
    limit_s = limit_s if budget_s is None else budget_s
    vw = (0.0, 0.0)
    t = 0.0
    eff = base.turn_efficiency
    while t < limit_s:
        _, reached = law.track(x, y)
        if reached:
            break
        vw = limit_command(*law.command(x, y, yaw), vw, base, dt)
        v, w = vw
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
        yaw += w * eff * dt
        t += dt
    for _ in range(int(BRAKE_MAX_S / dt)):
        if abs(vw[0]) < REST_MPS and abs(vw[1]) < REST_MPS:
            break
        vw = limit_command(0.0, 0.0, vw, base, dt)
        t += dt
    return t
