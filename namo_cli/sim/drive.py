"""Following paths with the differential-drive base, on the robot's *estimated* pose.

* :func:`drive_path`: an A* path by :class:`~namo_cli.sim.carrot.CarrotLaw` (a carrot
  ``sim.lookahead_m`` ahead, the PID cross-track correction, turns in place above
  :data:`~namo_cli.sim.carrot.TURN_IN_PLACE_RAD`, braking into the last point), whose
  noise-free rollout is the realistic tier's traverse-time estimate.
* :func:`turn_to`: turn in place to a heading.
* :func:`follow_pull`: a pull path of the non-holonomic lattice
  (:func:`~namo_cli.planning.motion.plan_pull` with ``nonholonomic=True``), cut into its
  primitives: turns in place and straight drives forward or in reverse.

Every follower reads the pose through :class:`~namo_cli.sim.noise.Perception`, so a
localisation error becomes a tracking error of the true robot, as on a real base. Each
ends on reaching its target, on its time budget (``budget``) or when no progress is made
for ``stuck_s`` (``stuck``: e.g. pushing against a wall); the result is the simple
tier's :class:`~namo_cli.sim.follower.FollowResult`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np

from namo_cli.params import RealisticParams, SimParams
from namo_cli.sim.carrot import (
    BRAKE_MAX_S,
    HEADING_GAIN,
    REST_MPS,
    CarrotLaw,
)
from namo_cli.sim.diffdrive import DiffDriveRobot
from namo_cli.sim.follower import FollowResult
from namo_cli.sim.noise import Perception
from namo_cli.sim.robot import wrap_angle
from namo_cli.sim.world import World

StepHook = Callable[[World], None]


def _step(world: World, on_step: StepHook | None) -> None:
    world.step()
    if on_step is not None:
        on_step(world)


def brake(world: World, robot: DiffDriveRobot, on_step: StepHook | None = None) -> None:
    """Ramp ``(v, omega)`` to zero within the limits, then hold still."""
    for _ in range(int(BRAKE_MAX_S / world.sim.time_step_s)):
        v, w = robot.vw
        if abs(v) < REST_MPS and abs(w) < REST_MPS:
            break
        robot.drive(0.0, 0.0)
        _step(world, on_step)
    robot.stop()


def drive_path(
    world: World,
    robot: DiffDriveRobot,
    perception: Perception,
    path_xy: np.ndarray,
    base: RealisticParams,
    sim: SimParams,
    *,
    budget_s: float,
    tolerance_m: float | None = None,
    reverse: bool = False,
    monitor: Callable[[World], bool] | None = None,
    monitor_period_s: float = 0.1,
    stuck_s: float = 6.0,
    along_track: bool = False,
    on_step: StepHook | None = None,
) -> FollowResult:
    """Drive along ``path_xy`` ``(N, 2)`` [m] and stop at its last point.

    Args:
        world, robot, perception: The world, its base and the robot's estimate.
        path_xy: Waypoints [m]; the first need not be the robot's position.
        base: Speed and acceleration limits.
        sim: ``lookahead_m``, PID gains, ``goal_tolerance_m`` (the default tolerance).
        budget_s: Simulated time allowed [s].
        tolerance_m: End within this distance of the last point (estimated) [m].
        reverse: Drive backwards (the heading points away from the motion).
        monitor: Called every ``monitor_period_s``; True stops the robot (``monitor``).
        monitor_period_s: The monitor's period [s] (a 10 Hz lidar).
        stuck_s: Fail when the distance left has not shrunk by 2 cm for this long [s].
        along_track: End when the distance left *along the path* is within tolerance
            (a lateral offset a differential drive cannot remove at the end is left),
            aiming past the end along the last segment: a straight drive that holds its
            line, for docking and for a pull's drives.
        on_step: Called after every physics step.
    """
    law = CarrotLaw(
        path_xy, base, sim, tolerance_m=tolerance_m, reverse=reverse, along_track=along_track
    )
    t0 = world.time_s
    held0 = world.held_s  # time held back for people is waiting, not being stuck
    next_monitor = monitor_period_s
    best_left, best_t = math.inf, 0.0
    max_cross = 0.0
    reason = "budget"
    while True:
        elapsed = world.time_s - t0
        x, y, yaw = perception.pose(world)
        left, reached = law.track(x, y)
        max_cross = max(max_cross, abs(law.err))
        if reached:
            reason = "reached"
            break
        if monitor is not None and elapsed + 1e-9 >= next_monitor:
            next_monitor += monitor_period_s
            if monitor(world):
                reason = "monitor"
                break
        moving = elapsed - (world.held_s - held0)
        if left < best_left - 0.02:
            best_left, best_t = left, moving
        elif moving - best_t >= stuck_s:
            reason = "stuck"
            break
        if elapsed >= budget_s:
            break
        robot.drive(*law.command(x, y, yaw))
        _step(world, on_step)
    brake(world, robot, on_step)
    x, y, _ = perception.pose(world)
    return FollowResult(reason == "reached", reason, world.time_s - t0, (x, y), max_cross)


def turn_to(
    world: World,
    robot: DiffDriveRobot,
    perception: Perception,
    yaw_rad: float,
    *,
    budget_s: float,
    tolerance_rad: float = 0.03,
    stuck_s: float = 6.0,
    monitor: Callable[[World], bool] | None = None,
    on_step: StepHook | None = None,
) -> FollowResult:
    """Turn in place to ``yaw_rad`` (estimated heading within ``tolerance_rad``).

    ``monitor`` is checked every step; True stops the turn (reason ``monitor``).
    """
    t0 = world.time_s
    held0 = world.held_s
    best, best_t = math.inf, 0.0
    reason = "budget"
    while True:
        elapsed = world.time_s - t0
        x, y, yaw = perception.pose(world)
        err = wrap_angle(yaw_rad - yaw)
        if abs(err) <= tolerance_rad:
            reason = "reached"
            break
        moving = elapsed - (world.held_s - held0)
        if abs(err) < best - 0.01:
            best, best_t = abs(err), moving
        elif moving - best_t >= stuck_s:
            reason = "stuck"
            break
        if elapsed >= budget_s:
            break
        if monitor is not None and monitor(world):
            reason = "monitor"
            break
        # Slow down into the target: the rate a yaw-acceleration-limited stop allows.
        w = min(
            HEADING_GAIN * abs(err), math.sqrt(2.0 * 0.8 * robot.base.yaw_accel_radps2 * abs(err))
        )
        robot.drive(0.0, math.copysign(max(w, 0.1), err))
        _step(world, on_step)
    brake(world, robot, on_step)
    x, y, _ = perception.pose(world)
    return FollowResult(reason == "reached", reason, world.time_s - t0, (x, y))


def pull_primitives(poses: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Cut a lattice pull path ``(N, 3)`` into ``("turn", pose)`` and ``("drive", poses)``.

    Consecutive states with the same heading form one straight drive (its last pose is
    the target); consecutive heading steps at one cell form one turn in place (up to
    half a turn, so the shortest way round is the planned one). The planner's exact
    first and last points (off the lattice by under a cell) join their neighbouring drive.
    """
    out: list[tuple[str, np.ndarray]] = []
    swept = 0.0  # of the current turn [rad]
    for a, b in itertools.pairwise(poses):
        step = wrap_angle(float(b[2] - a[2]))
        kind = "turn" if abs(step) > 1e-6 else "drive"
        if out and out[-1][0] == kind == "drive":
            out[-1] = ("drive", np.vstack([out[-1][1], b[None]]))
        elif kind == "drive":
            out.append(("drive", np.vstack([a[None], b[None]])))
        elif out and out[-1][0] == "turn" and abs(swept + step) < math.pi - 1e-6:
            swept += step
            out[-1] = ("turn", b.copy())
        else:
            swept = step
            out.append(("turn", b.copy()))
    return out


def follow_pull(
    world: World,
    robot: DiffDriveRobot,
    perception: Perception,
    poses: np.ndarray,
    base: RealisticParams,
    sim: SimParams,
    *,
    budget_s: float,
    stop_after_m: float | None = None,
    lever_m: float = 0.5,
    tolerance_m: float = 0.03,
    on_step: StepHook | None = None,
) -> FollowResult:
    """Execute a non-holonomic pull path: turns in place and straight drives.

    Args:
        poses: ``(N, 3)`` robot poses of the plan.
        budget_s: Simulated time allowed [s].
        stop_after_m: Stop with reason ``slip`` once the box has travelled this far
            (robot travel + lever x turn) [m]: where a drawn slip happens.
        lever_m: Robot-centre-to-box-centre distance [m], to measure box travel.
        tolerance_m: Position tolerance of each drive's end [m].
    """
    t0 = world.time_s
    travelled = 0.0
    last = robot.pose()
    slipped = False

    def hook(w: World) -> None:
        nonlocal travelled, last, slipped
        now = robot.pose()
        travelled += math.hypot(now[0] - last[0], now[1] - last[1])
        travelled += lever_m * abs(wrap_angle(now[2] - last[2]))
        last = now
        if on_step is not None:
            on_step(w)

    def guard(_w: World) -> bool:
        nonlocal slipped
        slipped = stop_after_m is not None and travelled >= stop_after_m
        return slipped

    for kind, data in pull_primitives(poses):
        left = budget_s - (world.time_s - t0)
        if kind == "turn":
            result = turn_to(
                world,
                robot,
                perception,
                float(data[2]),
                budget_s=left,
                monitor=guard,
                on_step=hook,
            )
        else:
            start_xy = np.asarray(perception.pose(world)[:2])
            end = data[-1]
            yaw = float(data[0, 2])
            fwd = np.array([math.cos(yaw), math.sin(yaw)])
            reverse = float(np.dot(end[:2] - start_xy, fwd)) < 0.0
            result = drive_path(
                world,
                robot,
                perception,
                np.vstack([start_xy, end[:2]]),
                base,
                sim,
                budget_s=left,
                tolerance_m=tolerance_m,
                reverse=reverse,
                monitor=guard,
                monitor_period_s=sim.time_step_s,
                along_track=True,
                on_step=hook,
            )
        if slipped:
            x, y, _ = perception.pose(world)
            return FollowResult(False, "slip", world.time_s - t0, (x, y))
        if not result.reached:
            return FollowResult(False, result.reason, world.time_s - t0, result.final_xy)
    x, y, _ = perception.pose(world)
    return FollowResult(True, "reached", world.time_s - t0, (x, y))
