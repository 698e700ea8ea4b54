"""Following a path among people: the dynamic window drives, the motion guard stays.

:func:`~namo_cli.sim.follower.follow_path` tracks the path with a PID and leaves people
to the robot's motion guard (:class:`~namo_cli.people.pedestrians.Pedestrians`), which only
slows or stops the robot in front of them. Head-on in a 1.2 or 1.4 m corridor that
deadlocks: the robot stands in the middle, the person cannot pass, and both wait until
the person gives up (``give_up_after_s``). :func:`follow_path_among_people` drives the
robot with the dynamic-window local planner
(:func:`~namo_cli.people.local_planner.local_velocity`) instead: every control period it
picks a velocity in reach of the current one that follows the path, keeps a margin to
people predicted at constant velocity and prefers passing on the right, so the robot
steps aside to the wall and lets the person by, as a person would.

Layers. The guard stays installed under the planner as the hard safety layer: the
planner's hard gap (``people.safety_margin_m`` plus ``extra_margin_m``) is a little above
the guard's, so the guard seldom has to cut in. When the planner reports the path out of
straight reach (``path_visible`` False, e.g. after a step aside round a corner) the
robot takes the plain follower's command (carrot plus PID, as ``follow_path``) for that
period. The yaw is held as ``follow_path`` holds it.

Giving way (:class:`GiveWay`, :mod:`namo_cli.people.pocket`). Stepping aside is not
always enough: in a 1 m corridor nobody can pass, and at a corner or beside a door the
step aside can leave the robot where the person must walk. A standoff (the follower
waiting, less than 0.3 m of progress for ``people.pocket_after_s``, a person within
1.2 m) sends the robot to the nearest place off that person's route, where it stands
until the route is clear of where it stood (or 15 s), then follows again. No pocket
found: it keeps waiting. The time is waiting, not being stuck.

Ending: as ``follow_path`` (reasons ``"reached"``, ``"monitor"``, ``"budget"``,
``"stuck"``), braking to rest within ``sim.goal_tolerance_m``. Time the guard held the
robot back (:attr:`World.held_s`) and time the planner waits for a person (``waiting``
with a person in range) is waiting, not being stuck: the stuck timer skips it.

Never backing off (``max_retreat_mps`` 0): the planner's social cost predicts a person at
constant velocity, so in a 1.2 m corridor, where the person cannot yet be seen to swerve,
it prefers to retreat before them at full speed (1-2 m) over standing aside. The command's
component backwards along the path is cut (what is left is the step aside); a standing
robot cannot touch anyone, and the guard still caps any move towards a person.

Measured (1/60 s steps, robot 1.0 -> 9.2 m along the middle of a 10 m corridor, one
person from 9.0 to 0.8 m and back; ``/work/t15p/dwa_try.py`` of issue 15): robot time to
goal 22.8 / 21.3 / 20.4 s in 1.2 / 1.4 / 1.6 m (``follow_path``: not within 120 s /
not within 120 s / 38.5 s, the person giving up after 20 s); 48 randomised head-on
encounters (1-2 people, 1.2-1.6 m) all reached with no contact, mean 20.4 s (``follow_path``:
22 of 48 not within 60 s). No people: 8 m straight 16.52 s (``follow_path`` 16.47 s).
Wall time about 0.7 s per simulated minute with one person (``follow_path`` 0.5 s).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from namo_cli.geometry.grid import GridSpec
from namo_cli.params import PeopleParams, RobotParams, SimParams
from namo_cli.people.local_planner import (
    LocalCommand,
    LocalPlannerConfig,
    local_velocity,
    static_clearance,
)
from namo_cli.people.pedestrians import Pedestrians
from namo_cli.people.pocket import (
    PocketConfig,
    distance_to_polyline,
    find_pocket,
    route_ahead,
)
from namo_cli.sim.follower import FollowResult, Polyline
from namo_cli.sim.robot import HolonomicRobot, wrap_angle
from namo_cli.sim.world import World

_YAW_GAIN = 2.0
"""Proportional gain holding the yaw [1/s] (as ``follow_path``)."""
_BRAKE_FRACTION = 0.8
"""Share of the acceleration limit the plain follower's end-of-path profile brakes with."""
_REST_SPEED_MPS = 0.01
"""The base counts as at rest below this speed [m/s]."""
MAX_SEGMENT_M = 0.2
"""Longest path segment handed to the planner [m]: it projects the robot segment by
segment within a window of arc, so short segments keep that search fine (a segment
longer than the window once held the robot on it, before ``_project`` measured the
window from the segment's end; A* paths have cell-long segments anyway)."""
STAND_MPS = 0.02
"""A commanded speed below this is standing [m/s]."""


@dataclass(frozen=True)
class DwaFollowConfig:
    """What the dynamic window adds to the robot, people and sim parameters.

    Attributes:
        control_period_s: Time between two planner calls [s]; rounded to whole physics
            steps.
        extra_margin_m: The planner's hard gap to people exceeds the guard's
            ``people.safety_margin_m`` by this [m], so the guard seldom cuts in.
        lookahead_m: The planner's carrot distance along the path [m].
        goal_fraction: The planner's goal tolerance as a share of ``sim.goal_tolerance_m``;
            below 1 it keeps speed into the tolerance (the follower stops there) [-].
        max_retreat_mps: Largest speed backwards along the path [m/s] (module docstring);
            None leaves the planner's command as it is.
    """

    control_period_s: float = 0.1
    extra_margin_m: float = 0.02
    lookahead_m: float = 0.5
    goal_fraction: float = 0.25
    max_retreat_mps: float | None = 0.0


def planner_config(
    robot_params: RobotParams,
    sim_params: SimParams,
    people_params: PeopleParams,
    config: DwaFollowConfig = DwaFollowConfig(),
) -> LocalPlannerConfig:
    """The local planner's configuration for this robot among these people.

    Args:
        robot_params: Radius, speed and acceleration limits.
        sim_params: Time step and goal tolerance.
        people_params: The guard's ``safety_margin_m`` (pulls are not this module's).
        config: The follower's own settings.

    Returns:
        The planner configuration (its control period a whole number of physics steps).
    """
    dt = sim_params.time_step_s
    period = max(1, round(config.control_period_s / dt)) * dt
    return LocalPlannerConfig(
        radius_m=robot_params.radius_m,
        max_speed_mps=robot_params.speed_mps,
        max_accel_mps2=robot_params.accel_mps2,
        control_period_s=period,
        lookahead_m=config.lookahead_m,
        goal_tolerance_m=config.goal_fraction * sim_params.goal_tolerance_m,
        safety_margin_m=people_params.safety_margin_m + config.extra_margin_m,
    )


class PlainCommand:
    """``follow_path``'s command (carrot plus PID on the cross-track error), with its state."""

    def __init__(self, path: Polyline, robot_params: RobotParams, sim_params: SimParams) -> None:
        self.path = path
        self.cruise = robot_params.speed_mps
        self.brake = _BRAKE_FRACTION * robot_params.accel_mps2
        self.look = sim_params.lookahead_m
        self.gains = (sim_params.follower_kp, sim_params.follower_ki, sim_params.follower_kd)
        self.dt = sim_params.time_step_s
        self.integral = 0.0
        self.prev_err: float | None = None

    def reset(self) -> None:
        self.integral, self.prev_err = 0.0, None

    def __call__(
        self, x: float, y: float, s: float, seg: int, err: float, tx: float, ty: float
    ) -> tuple[float, float]:
        path = self.path
        gx, gy = path.end
        dist_goal = math.hypot(gx - x, gy - y)
        left = max(path.length_m - s, dist_goal)
        if path.length_m - s <= self.look:
            cx, cy, norm, corr = gx - x, gy - y, dist_goal, 0.0
            self.reset()
        else:
            px, py = path.point_at(s + self.look, seg)
            cx, cy = px - x, py - y
            norm = math.hypot(cx, cy)
            self.integral += err * self.dt
            deriv = 0.0 if self.prev_err is None else (err - self.prev_err) / self.dt
            self.prev_err = err
            kp, ki, kd = self.gains
            corr = kp * err + ki * self.integral + kd * deriv
        speed = min(self.cruise, math.sqrt(2.0 * self.brake * left))
        vx, vy = (speed * cx / norm, speed * cy / norm) if norm > 1e-9 else (0.0, 0.0)
        # the tangent's left normal is (-ty, tx); a positive error (left) pushes right
        return vx + corr * ty, vy - corr * tx


def follow_path_among_people(
    world: World,
    robot: HolonomicRobot,
    path_xy: np.ndarray,
    robot_params: RobotParams,
    sim_params: SimParams,
    people: Pedestrians,
    *,
    static: np.ndarray,
    spec: GridSpec,
    monitor: Callable[[World], bool] | None = None,
    monitor_period_s: float = 0.1,
    budget_s: float | None = None,
    stuck_s: float = 3.0,
    stuck_progress_m: float = 0.02,
    config: DwaFollowConfig = DwaFollowConfig(),
) -> FollowResult:
    """Drive the robot along ``path_xy`` among people and stop at its last point.

    Args:
        world: The world to step (``people`` installed in it).
        robot: The robot to drive (its motion guard stays on).
        path_xy: ``(N, 2)`` waypoints [m]; the first need not be the robot's position.
        robot_params: Radius, cruise speed and acceleration limit.
        sim_params: Time step, ``goal_tolerance_m``, the plain follower's gains.
        people: The world's pedestrians (the crowd may be empty).
        static: ``(H, W) bool`` obstacles the planner keeps clear of (the static map; OR
            the boxes in to keep clear of them too).
        spec: The grid of ``static``.
        monitor: Called with the world every ``monitor_period_s`` of simulated time;
            True stops the robot.
        monitor_period_s: Monitor period [s].
        budget_s: Simulated time allowed for this call [s];
            ``sim_params.episode_budget_s`` when None.
        stuck_s: Fail when the distance left has not shrunk by ``stuck_progress_m`` for
            this long [s], not counting time held back or waiting for people.
        stuck_progress_m: Progress that counts [m].
        config: The planner's settings beyond the parameters.

    Returns:
        How it ended, the time spent and where the robot rests (as ``follow_path``).
    """
    cfg = planner_config(robot_params, sim_params, people.params, config)
    clear = static_clearance(static, spec)
    return _follow(
        world, robot, path_xy, robot_params, sim_params, people, clear, spec, cfg,
        config.max_retreat_mps, monitor, monitor_period_s, budget_s, stuck_s, stuck_progress_m,
    )  # fmt: skip


def _follow(
    world: World,
    robot: HolonomicRobot,
    path_xy: np.ndarray,
    robot_params: RobotParams,
    sim_params: SimParams,
    people: Pedestrians,
    clear: np.ndarray,
    spec: GridSpec,
    cfg: LocalPlannerConfig,
    retreat: float | None,
    monitor: Callable[[World], bool] | None,
    monitor_period_s: float,
    budget_s: float | None,
    stuck_s: float,
    stuck_progress_m: float,
) -> FollowResult:
    """:func:`follow_path_among_people` with the clearance map and planner config built."""
    path = Polyline(path_xy)
    points = densify(np.array(path.points, dtype=np.float64), MAX_SEGMENT_M)
    plain = PlainCommand(path, robot_params, sim_params)
    dt = sim_params.time_step_s
    period_steps = max(1, round(cfg.control_period_s / dt))
    budget = sim_params.episode_budget_s if budget_s is None else budget_s
    tol = sim_params.goal_tolerance_m
    gx, gy = path.end
    window = sim_params.lookahead_m + cfg.lookahead_m + 2.0 * robot_params.speed_mps + 0.5

    t0 = world.time_s
    next_monitor = monitor_period_s
    yaw0 = robot.pose()[2]
    seg, s, index = 0, 0.0, 0
    excused = 0.0  # time held back or waiting for people [s]
    best_left, best_left_t = math.inf, 0.0
    max_cross = 0.0
    reason = "budget"
    steps = 0
    target = np.zeros(2)
    use_plain = waiting = False
    give_way = GiveWay(people, clear, spec, robot_params.radius_m)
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
        moving = elapsed - excused
        if left < best_left - stuck_progress_m:
            best_left, best_left_t = left, moving
        elif moving - best_left_t >= stuck_s:
            reason = "stuck"
            break
        if elapsed >= budget:
            reason = "budget"
            break

        give_way.progress(left, elapsed)
        if give_way.active:
            # Giving way (a pocket off a person's route): waiting, not being stuck.
            vx, vy = give_way.command(np.array([x, y]), elapsed, steps % period_steps == 0)
            if not give_way.active:
                plain.reset()
            robot.command(float(vx), float(vy), -_YAW_GAIN * wrap_angle(yaw - yaw0))
            world.step()
            steps += 1
            excused += dt
            continue
        if steps % period_steps == 0:
            crowd = people.crowd
            # The limiter's state is what the window is reachable from.
            last = np.array(robot.last_command[:2])
            command = local_velocity(
                np.array([x, y]), last, points, clear, spec,
                crowd.positions, crowd.velocities, crowd.radii, cfg, index,
            )  # fmt: skip
            index = command.path_index
            if use_plain and command.path_visible:
                plain.reset()
            use_plain = not command.path_visible
            target, waiting = window_target(command, (tx, ty), path.length_m - s, cfg, retreat)
            if waiting and give_way.start(np.array([x, y]), elapsed):
                continue
        vx, vy = plain(x, y, s, seg, err, tx, ty) if use_plain else (target[0], target[1])
        held = world.held_s
        robot.command(float(vx), float(vy), -_YAW_GAIN * wrap_angle(yaw - yaw0))
        world.step()
        steps += 1
        if waiting or world.held_s > held:
            excused += dt

    steps += _brake_to_rest(world, robot)
    x, y, _ = robot.pose()
    if reason == "reached" and math.hypot(gx - x, gy - y) > tol:
        # braking overshot the tolerance: come back (a short second approach)
        rest = _follow(
            world, robot, np.array([[gx, gy]]), robot_params, sim_params, people, clear,
            spec, cfg, retreat, None, monitor_period_s, max(budget - steps * dt, 0.0), stuck_s,
            stuck_progress_m,
        )  # fmt: skip
        return FollowResult(
            rest.reached,
            rest.reason,
            world.time_s - t0,
            rest.final_xy,
            max(max_cross, rest.max_cross_track_m),
        )
    return FollowResult(reason == "reached", reason, world.time_s - t0, (x, y), max_cross)


def window_target(
    command: LocalCommand,
    tangent: tuple[float, float],
    left_m: float,
    cfg: LocalPlannerConfig,
    retreat_mps: float | None,
) -> tuple[np.ndarray, bool]:
    """The planner's velocity with the no-backing-off rule, and whether it is a wait.

    Args:
        command: The planner's command of this control period.
        tangent: Unit tangent of the path where the robot projects on it.
        left_m: Path length left from that point [m].
        cfg: The planner's configuration (lookahead, comfort margin).
        retreat_mps: Largest speed backwards along the path (None: no limit).

    Returns:
        The target velocity ``(2,)`` [m/s], and True when following it is waiting for
        people (standing for one, or giving way to one close by; standing with no one
        about is not).
    """
    target = command.velocity_mps
    tx, ty = tangent
    # Only for a person in view, and not at the path's end: past it (a step aside near
    # the goal) the way back to the goal is backwards along the path.
    if retreat_mps is not None and math.isfinite(command.min_gap_m) and left_m > cfg.lookahead_m:
        along = target[0] * tx + target[1] * ty
        if along < -retreat_mps:
            target = target + (-retreat_mps - along) * np.array([tx, ty])
    standing = not command.reached and math.hypot(*target) < STAND_MPS
    waiting = command.min_gap_m < cfg.comfort_margin_m or (
        standing and math.isfinite(command.min_gap_m)
    )
    return target, waiting


def densify(points: np.ndarray, max_len_m: float) -> np.ndarray:
    """``(N, 2)`` polyline -> the same polyline with no segment longer than ``max_len_m``."""
    if len(points) < 2:
        return np.vstack([points, points])
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        n = max(1, math.ceil(math.hypot(*(b - a)) / max_len_m))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.vstack(out)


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


class GiveWay:
    """The follower's pocket manoeuvre (:mod:`namo_cli.people.pocket`): after a standoff,
    drive to the nearest place off the person's route, stand there until the route is
    clear of the place the robot left (or ``hold_s``), then hand back to the follower."""

    def __init__(
        self, people: Pedestrians, clear: np.ndarray, spec: GridSpec, robot_radius_m: float
    ) -> None:
        self.people = people
        self.clear = clear
        self.spec = spec
        self.radius = robot_radius_m
        self.config = PocketConfig(after_s=people.params.pocket_after_s)
        self.gap = people.params.safety_margin_m
        self.active = False
        self.best_left, self.since = math.inf, 0.0
        self.until = 0.0  # no pocket before this (after one that did not help) [s]
        self.pocket = self.left_from = np.zeros(2)
        self.person, self.phase, self.phase_t0 = -1, "", 0.0

    def progress(self, left_m: float, elapsed_s: float) -> None:
        """Note the path left [m]: progress of ``progress_m`` ends a standoff."""
        if left_m < self.best_left - self.config.progress_m:
            self.best_left, self.since = left_m, elapsed_s

    def start(self, xy: np.ndarray, elapsed_s: float) -> bool:
        """A wait of the follower: True when it turns into giving way (a pocket found)."""
        cfg = self.config
        if cfg.after_s <= 0 or elapsed_s - self.since < cfg.after_s or elapsed_s < self.until:
            return False
        crowd = self.people.crowd
        if not crowd.count:
            return False
        d = np.hypot(*(crowd.positions - xy).T)
        k = int(np.argmin(d))
        if d[k] > cfg.trigger_m:
            return False
        route = route_ahead(crowd.positions[k], crowd.route(k), cfg.route_m)
        pocket = find_pocket(
            xy, route, crowd.positions, crowd.radii, self.clear, self.spec, self.radius,
            self.gap, cfg,
        )  # fmt: skip
        if pocket is None:
            self.since = elapsed_s - cfg.after_s + 1.0  # look again in a second
            return False
        self.active, self.pocket, self.left_from, self.person = True, pocket, xy.copy(), k
        self.phase, self.phase_t0 = "approach", elapsed_s
        self.people.s.pockets += 1
        return True

    def command(self, xy: np.ndarray, elapsed_s: float, control: bool) -> tuple[float, float]:
        """The velocity [m/s] of this step; ends the manoeuvre when it is over."""
        cfg = self.config
        if self.phase == "approach":
            to = self.pocket - xy
            dist = float(math.hypot(*to))
            if dist > 0.03 and elapsed_s - self.phase_t0 < cfg.approach_s:
                v = min(cfg.speed_mps, 1.5 * dist)
                return float(to[0] / dist * v), float(to[1] / dist * v)
            self.phase, self.phase_t0 = "hold", elapsed_s
        if control:
            crowd = self.people.crowd
            k = self.person
            route = route_ahead(crowd.positions[k], crowd.route(k), cfg.route_m)
            need = self.radius + float(crowd.radii[k]) + self.gap + cfg.extra_gap_m
            passed = float(np.min(distance_to_polyline(self.left_from, route))) >= need
            if passed or elapsed_s - self.phase_t0 >= cfg.hold_s:
                self.active = False
                # Held out in vain: the person is held up by something else.
                self.since = elapsed_s
                if not passed:
                    self.until = elapsed_s + cfg.retry_after_s
        return 0.0, 0.0
