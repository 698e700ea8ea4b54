"""Local avoidance of people for a holonomic disc robot: a dynamic window over velocities.

The global plan stays an A* path; this planner turns it into one velocity command per
control period, in the spirit of the dynamic window approach (Fox, Burgard & Thrun 1997)
written for a holonomic base, with people predicted at constant velocity:

1. **Preferred velocity.** Project the robot on the path (from ``path_index`` on, within
   a few metres of arc), aim at the farthest point up to ``lookahead_m`` further along
   that is in straight reach (line of sight at the robot's clearance), at
   ``min(max_speed, sqrt(2 a d), a T d / goal_tolerance)`` where ``d`` is the path
   distance left and ``T`` the control period, so the robot can always stop at the goal,
   and is slow enough to stop within one period once inside the tolerance.
2. **Dynamic window.** Candidates are the velocities reachable within one control
   period: ``v + dv`` with ``|dv| <= max_accel * control_period`` (rings x headings), the
   current velocity, the preferred velocity clipped to the window and the full-braking
   velocity, all capped at ``max_speed``.
3. **Admissible** (hard): along the candidate's *braking trajectory* (the candidate for
   one control period, then full braking to rest), the robot's clearance to static
   obstacles stays at least ``radius_m`` (or does not shrink, when already below), and the
   gap to every person, predicted both at constant velocity and standing still, stays at
   least ``safety_margin_m`` or at least what full braking gives (when braking itself
   cannot keep the margin, only moves that are no worse are allowed), and the end of the
   braking trajectory stays within ``max_deviation_m`` of the path. Full braking is
   always admissible, so there is always a command.
4. **Cost** (soft): ``|v - v_pref|^2 / v_max^2`` (follow the path) ``+ social_weight *
   sum_j (1 - g_j / comfort_margin)^2 [g_j < comfort_margin]`` (``g_j`` the smallest
   predicted gap to
   person ``j`` over ``horizon_s`` at constant velocities; a trajectory stops where it
   would reach a wall) ``+ keep_right_weight * max(0, v . left) / v_max``, a slight
   preference for passing on the right that breaks head-on symmetry.

The admissible candidate of least cost is the command. When the preferred velocity
would bring the robot towards a person, the cost makes it slow down, step aside or
stop (``waiting``) until the way is clear.

A pull (the robot drags a box) does not steer around people: the motion guard of
:mod:`namo_cli.people.pedestrians` pauses it while it would move the box towards someone.

Call :func:`local_velocity` every ``control_period_s`` and integrate its command over
that period; its acceleration bound holds only then.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from namo_cli.errors import ParamsError
from namo_cli.geometry.grid import GridSpec
from namo_cli.geometry.inflate import distance_to_obstacles_m
from namo_cli.people.crowd import segment_clear

# Sampling step of the predicted trajectories [s].
_DT_SAMPLE_S = 0.05


@dataclass(frozen=True)
class LocalPlannerConfig:
    """The robot and the dynamic window (defaults: DESIGN.md section 2 robot).

    Attributes:
        radius_m: Robot disc radius [m].
        max_speed_mps: Speed limit [m/s].
        max_accel_mps2: Acceleration (and braking) limit [m/s^2].
        control_period_s: Time between two commands [s].
        horizon_s: Prediction horizon of the social cost [s].
        lookahead_m: Carrot distance along the path [m].
        goal_tolerance_m: The goal is reached within this distance [m].
        safety_margin_m: Hard minimum robot-person gap along the braking trajectory [m].
        comfort_margin_m: Predicted gaps below this cost [m].
        social_weight: Weight of the social cost against path following [-].
        keep_right_weight: Weight of the pass-on-the-right preference [-].
        n_headings: Directions of the velocity samples in the window.
        n_rings: Magnitudes of the velocity samples in the window.
        max_deviation_m: The robot keeps within this distance of the path [m].
        relevance_m: People farther than this are ignored [m].
    """

    radius_m: float = 0.25
    max_speed_mps: float = 0.5
    max_accel_mps2: float = 1.0
    control_period_s: float = 0.1
    horizon_s: float = 2.0
    lookahead_m: float = 0.5
    goal_tolerance_m: float = 0.05
    safety_margin_m: float = 0.1
    comfort_margin_m: float = 0.6
    social_weight: float = 3.0
    keep_right_weight: float = 0.1
    n_headings: int = 16
    n_rings: int = 3
    max_deviation_m: float = 1.0
    relevance_m: float = 6.0

    def __post_init__(self) -> None:
        positive = (
            "radius_m",
            "max_speed_mps",
            "max_accel_mps2",
            "control_period_s",
            "horizon_s",
            "lookahead_m",
            "goal_tolerance_m",
            "comfort_margin_m",
            "relevance_m",
            "max_deviation_m",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ParamsError(f"local_planner.{name} must be > 0")
        if self.safety_margin_m < 0:
            raise ParamsError("local_planner: safety_margin_m must be >= 0")
        if self.n_headings < 4 or self.n_rings < 1:
            raise ParamsError("local_planner: need n_headings >= 4 and n_rings >= 1")


@dataclass(frozen=True)
class LocalCommand:
    """One velocity command.

    Attributes:
        velocity_mps: ``(2,)`` commanded velocity [m/s].
        path_index: Index of the path segment the robot is on; pass it back next time.
        reached: The robot is within ``goal_tolerance_m`` of the path's end.
        waiting: The robot stands (speed < 0.02 m/s) short of its goal.
        min_gap_m: Smallest predicted gap to a person over the horizon [m] (inf if none).
        deviation_m: Distance from the robot to the path [m].
        path_visible: Some point of the path ahead is in straight reach; when False the
            robot has lost the path (e.g. behind a wall) and the caller should re-plan.
    """

    velocity_mps: np.ndarray
    path_index: int
    reached: bool
    waiting: bool
    min_gap_m: float
    deviation_m: float
    path_visible: bool


def static_clearance(static: np.ndarray, spec: GridSpec) -> np.ndarray:
    """``(H, W)`` distance [m] from each cell centre to the nearest obstacle (edge = wall).

    Compute it once per static map and pass it to :func:`local_velocity`.
    """
    return distance_to_obstacles_m(np.asarray(static, dtype=bool), spec.resolution_m)


@numba.njit(cache=True)
def _clear_at(clear, x, y, x0, y0, res):
    """Clearance [m] of the cell containing ``(x, y)``; 0 off the grid."""
    h, w = clear.shape
    j = int(math.floor((x - x0) / res))
    i = int(math.floor((y - y0) / res))
    if i < 0 or j < 0 or i >= h or j >= w:
        return 0.0
    return clear[i, j]


@numba.njit(cache=True)
def _evaluate(cands, p, q, u, rq, r, a_max, tc, horizon, dts, clear, x0, y0, res, comfort):
    """Per candidate: static admissibility, braking gaps (moving, standing), social cost.

    Braking trajectories are sampled every ``dts``, the horizon every ``2 dts`` [s].
    """
    m = cands.shape[0]
    npeople = q.shape[0]
    static_ok = np.ones(m, dtype=np.bool_)
    gap_cv = np.full(m, np.inf)
    gap_st = np.full(m, np.inf)
    social = np.zeros(m)
    min_gap = np.full(m, np.inf)
    c0 = min(_clear_at(clear, p[0], p[1], x0, y0, res), r) - 1e-9
    dth = 2.0 * dts
    n_h = int(math.ceil(horizon / dth))
    traj = np.empty((n_h + 1, 2))
    for c in range(m):
        vx, vy = cands[c, 0], cands[c, 1]
        speed = math.hypot(vx, vy)
        t_stop = tc + speed / a_max
        n_brake = int(math.ceil(t_stop / dts)) + 1
        for k in range(n_brake + 1):
            t = min(k * dts, t_stop)
            if t <= tc:
                x = p[0] + vx * t
                y = p[1] + vy * t
            else:
                tb = t - tc
                s = speed * tb - 0.5 * a_max * tb * tb
                x = p[0] + vx * tc + vx / speed * s
                y = p[1] + vy * tc + vy / speed * s
            if _clear_at(clear, x, y, x0, y0, res) < c0:
                static_ok[c] = False
            for j in range(npeople):
                g = math.hypot(x - q[j, 0] - u[j, 0] * t, y - q[j, 1] - u[j, 1] * t) - r - rq[j]
                gap_cv[c] = min(gap_cv[c], g)
                g = math.hypot(x - q[j, 0], y - q[j, 1]) - r - rq[j]
                gap_st[c] = min(gap_st[c], g)
        # Social cost: constant velocity over the horizon, halted where a wall would be hit.
        hx, hy = p[0], p[1]
        for k in range(n_h + 1):
            if k > 0:
                nx = p[0] + vx * k * dth
                ny = p[1] + vy * k * dth
                if _clear_at(clear, nx, ny, x0, y0, res) >= c0:
                    hx, hy = nx, ny
                else:
                    for kk in range(k, n_h + 1):
                        traj[kk, 0] = hx
                        traj[kk, 1] = hy
                    break
            traj[k, 0] = hx
            traj[k, 1] = hy
        for j in range(npeople):
            gj = np.inf
            for k in range(n_h + 1):
                t = k * dth
                g = math.hypot(
                    traj[k, 0] - q[j, 0] - u[j, 0] * t, traj[k, 1] - q[j, 1] - u[j, 1] * t
                )
                gj = min(gj, g - r - rq[j])
            min_gap[c] = min(min_gap[c], gj)
            if gj < comfort:
                # Unclamped below 0: a predicted overlap costs more the deeper it is, so
                # the robot still has a way out when a person walks straight at it.
                social[c] += (1.0 - gj / comfort) ** 2
    return static_ok, gap_cv, gap_st, social, min_gap


def _project(path: np.ndarray, p: np.ndarray, start: int, window_m: float) -> tuple[int, float]:
    """Segment index and arc length [m] of the point of ``path`` nearest to ``p``.

    Only segments from ``start`` on whose start lies within ``window_m`` of arc past the
    end of segment ``start`` are searched, so the robot never skips ahead to where a winding
    path passes close by.
    """
    seg = np.diff(path, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    arc = np.concatenate([[0.0], np.cumsum(length)])
    start = min(max(start, 0), len(seg) - 1)
    # measured from the end of segment `start`: a long segment must not trap the search
    stop = int(np.searchsorted(arc, arc[start + 1] + window_m, side="right"))
    stop = min(max(stop, start + 1), len(seg))
    a, d, lens = path[start:stop], seg[start:stop], length[start:stop]
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.maximum(lens**2, 1e-12), 0.0, 1.0)
    near = a + t[:, None] * d
    k = int(np.argmin(np.hypot(*(near - p).T)))
    return start + k, float(arc[start + k] + t[k] * lens[k])


@numba.njit(cache=True)
def _distance_to_segments(points, path, start, stop):
    """``(K,)`` distance [m] from each point to the polyline ``path[start : stop + 1]``."""
    out = np.full(points.shape[0], np.inf)
    for k in range(points.shape[0]):
        px, py = points[k, 0], points[k, 1]
        for i in range(start, stop):
            ax, ay = path[i, 0], path[i, 1]
            dx, dy = path[i + 1, 0] - ax, path[i + 1, 1] - ay
            dd = dx * dx + dy * dy
            t = 0.0 if dd <= 1e-18 else min(max(((px - ax) * dx + (py - ay) * dy) / dd, 0.0), 1.0)
            out[k] = min(out[k], math.hypot(px - ax - t * dx, py - ay - t * dy))
    return out


def _distance_to_path(
    points: np.ndarray, path: np.ndarray, arc: np.ndarray, start: int, window_m: float
) -> np.ndarray:
    """``(K,)`` distance [m] from each point to the path's window (see :func:`_project`)."""
    # measured from the end of segment `start`: a long segment must not trap the search
    stop = int(np.searchsorted(arc, arc[start + 1] + window_m, side="right"))
    stop = min(max(stop, start + 1), len(path) - 1)
    return _distance_to_segments(np.ascontiguousarray(points), path, start, stop)


def _point_at(path: np.ndarray, arc: np.ndarray, s: float) -> np.ndarray:
    """The point of ``path`` at arc length ``s`` [m] (clamped to the ends)."""
    s = min(max(s, 0.0), float(arc[-1]))
    k = min(int(np.searchsorted(arc, s, side="right")) - 1, len(path) - 2)
    seg = arc[k + 1] - arc[k]
    t = 0.0 if seg <= 0 else (s - arc[k]) / seg
    return path[k] + t * (path[k + 1] - path[k])


def _candidates(v: np.ndarray, v_pref: np.ndarray, config: LocalPlannerConfig) -> np.ndarray:
    """Velocities of the dynamic window (module docstring, step 2)."""
    w = config.max_accel_mps2 * config.control_period_s
    angles = 2.0 * np.pi * np.arange(config.n_headings) / config.n_headings
    rings = w * np.arange(1, config.n_rings + 1) / config.n_rings
    dv = (rings[:, None, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)).reshape(-1, 2)
    toward = v_pref - v
    n = float(np.hypot(*toward))
    pref = v + (toward if n <= w else toward * (w / n))
    speed = float(np.hypot(*v))
    brake = v * max(0.0, 1.0 - w / speed) if speed > 0 else v.copy()
    cands = np.vstack([brake, v, pref, v + dv])
    speeds = np.hypot(cands[:, 0], cands[:, 1])
    over = speeds > config.max_speed_mps
    cands[over] *= (config.max_speed_mps / speeds[over])[:, None]
    return np.ascontiguousarray(cands)


def local_velocity(
    position_m: np.ndarray,
    velocity_mps: np.ndarray,
    path_m: np.ndarray,
    clearance_m: np.ndarray,
    spec: GridSpec,
    people_xy: np.ndarray,
    people_vel: np.ndarray,
    people_radii: np.ndarray,
    config: LocalPlannerConfig,
    path_index: int = 0,
) -> LocalCommand:
    """The velocity command that follows ``path_m`` and keeps clear of people.

    Args:
        position_m: ``(2,)`` robot centre [m] (the base is holonomic: yaw plays no part).
        velocity_mps: ``(2,)`` current robot velocity [m/s].
        path_m: ``(N, 2)`` global path [m], start to goal (e.g. A* cell centres).
        clearance_m: ``(H, W)`` from :func:`static_clearance`.
        spec: The grid of ``clearance_m``.
        people_xy: ``(P, 2)`` people's centres [m].
        people_vel: ``(P, 2)`` their velocities [m/s].
        people_radii: ``(P,)`` their radii [m].
        config: Robot limits and planner weights.
        path_index: Segment the robot was on at the previous call (0 at first).

    Returns:
        The command.
    """
    p = np.asarray(position_m, dtype=float).reshape(2)
    v = np.asarray(velocity_mps, dtype=float).reshape(2)
    path = np.ascontiguousarray(np.asarray(path_m, dtype=float).reshape(-1, 2))
    if len(path) == 1:
        path = np.vstack([path, path])
    q = np.asarray(people_xy, dtype=float).reshape(-1, 2)
    u = np.asarray(people_vel, dtype=float).reshape(-1, 2)
    rq = np.asarray(people_radii, dtype=float).reshape(-1)
    near = np.hypot(q[:, 0] - p[0], q[:, 1] - p[1]) < config.relevance_m
    q, u, rq = (np.ascontiguousarray(x[near]) for x in (q, u, rq))

    seg = np.hypot(*np.diff(path, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    window = config.lookahead_m + 2.0 * config.max_speed_mps + 1.0
    index, s = _project(path, p, path_index, window)
    to_goal = float(np.hypot(*(path[-1] - p)))
    reached = to_goal < config.goal_tolerance_m
    foot = _point_at(path, arc, s)
    deviation = float(np.hypot(*(foot - p)))
    left = max(float(arc[-1]) - s, 0.0) + deviation
    clear = np.ascontiguousarray(clearance_m, dtype=np.float64)
    x0, y0, res = spec.origin_x_m, spec.origin_y_m, spec.resolution_m
    # Aim at the farthest point up to the lookahead that the robot can drive to straight.
    thr = min(float(_clear_at(clear, p[0], p[1], x0, y0, res)), config.radius_m) - 1e-6
    carrot, visible = foot, False
    for frac in (1.0, 0.75, 0.5, 0.25, 0.0):
        point = _point_at(path, arc, s + frac * config.lookahead_m)
        if segment_clear(p[0], p[1], point[0], point[1], clear, x0, y0, res, thr):
            carrot, visible = point, True
            break
    aim = carrot - p
    dist = float(np.hypot(*aim))
    if reached or dist < 1e-9:
        v_pref = np.zeros(2)
    else:
        # 0.9 a: brake a little before the limit, so discrete windows never overshoot; the
        # linear term arrives within the tolerance slow enough to stop in one period.
        a_max, tc = config.max_accel_mps2, config.control_period_s
        speed = min(
            config.max_speed_mps,
            math.sqrt(2.0 * 0.9 * a_max * left),
            a_max * tc / config.goal_tolerance_m * left,
        )
        v_pref = aim / dist * min(speed, dist / tc)

    cands = _candidates(v, v_pref, config)
    static_ok, gap_cv, gap_st, social, min_gap = _evaluate(
        cands, p, q, u, rq, config.radius_m, config.max_accel_mps2, config.control_period_s,
        config.horizon_s, _DT_SAMPLE_S, clear, x0, y0, res, config.comfort_margin_m,
    )  # fmt: skip
    margin = config.safety_margin_m
    admissible = (
        static_ok
        & (gap_cv >= min(margin, gap_cv[0]) - 1e-9)
        & (gap_st >= min(margin, gap_st[0]) - 1e-9)
    )
    # Stay near the path (a step aside into a door must not lose it): the braking end
    # point keeps within max_deviation_m of it, or gets no farther when already beyond.
    speeds = np.hypot(cands[:, 0], cands[:, 1])
    reach = config.control_period_s + speeds / (2.0 * config.max_accel_mps2)
    ends = p + cands * reach[:, None]
    admissible &= _distance_to_path(ends, path, arc, index, window) <= max(
        config.max_deviation_m, deviation + 1e-9
    )
    admissible[0] = True  # full braking (candidate 0) is always allowed
    vmax = config.max_speed_mps
    track = np.sum((cands - v_pref) ** 2, axis=1) / vmax**2
    heading = v_pref if np.hypot(*v_pref) > 1e-9 else (path[-1] - p)
    hn = float(np.hypot(*heading))
    left_normal = np.array([-heading[1], heading[0]]) / hn if hn > 1e-9 else np.zeros(2)
    keep_right = np.maximum(cands @ left_normal, 0.0) / vmax
    cost = track + config.social_weight * social + config.keep_right_weight * keep_right
    cost[~admissible] = np.inf
    best = int(np.argmin(cost))
    command = cands[best].copy()
    speed = float(np.hypot(*command))
    return LocalCommand(
        velocity_mps=command,
        path_index=index,
        reached=reached,
        waiting=(not reached) and speed < 0.02,
        min_gap_m=float(min_gap[best]),
        deviation_m=deviation,
        path_visible=visible,
    )
