"""Executing a realistic removal: dock, load (retried), pull (may slip), unload.

The plan comes from :mod:`namo_cli.removal.diffdrive_plan`. Execution acts on the robot's
estimates (:class:`~namo_cli.sim.noise.Perception`) and goes beyond the paper
(its future work):

* docking aims at the grasp carried with the box as seen from the pre-grasp pose (a
  fresh look, :data:`LOOK_FRAMES` frames), not at the estimate the plan was made on;
* a load *misses* when the gripper ends farther than ``realistic.grasp_tolerance_m``
  from the real box, and fails at random with ``realistic.load_failure_prob``; a
  failed load is retried (back off, look again, re-plan, dock again) at most
  ``realistic.max_load_attempts`` times, then the removal has failed (``load_failed``,
  or ``replan_<reason>`` when the last look found no plan);
* once loaded, the pull is planned again from what the robot sees (the box right in
  front of its gripper) and followed primitive by primitive
  (:func:`~namo_cli.sim.drive.follow_pull`);
* a pull may slip (``realistic.slip_prob``): the box is let go where it is, lands a
  little off, and the removal ends with reason ``slip`` for the episode to re-detect
  and re-decide.

Every attempt is in the outcome.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from namo_cli.belief import Belief, KnownBox, distance_to_box_m
from namo_cli.geometry.grid import rasterize_rectangle
from namo_cli.params import Params
from namo_cli.removal.diffdrive_plan import moved_with, plan_realistic_removal, replan_pull
from namo_cli.removal.types import RemovalOutcome, RemovalPlan
from namo_cli.sim.diffdrive import RealisticWorld
from namo_cli.sim.drive import drive_path, follow_pull, turn_to
from namo_cli.sim.noise import Perception
from namo_cli.sim.world import World
from namo_cli.timing import PlanningClock

#: Docking ends this close to the grasp pose along the approach [m].
DOCK_TOLERANCE_M = 0.01
#: Camera frames averaged when the robot looks at the box before and after handling it.
LOOK_FRAMES = 5


def grasp_miss_m(
    world: World, box_name: str, box_size_m: tuple[float, float], reach_m: float
) -> float:
    """How far the gripper (``reach_m`` ahead of the true robot centre) is from the real box [m].

    0 when it touches or is inside the box (the box id, hence its size, is known).
    """
    assert world.robot is not None
    x, y, yaw = world.robot.pose()
    tip = np.array([[x + reach_m * math.cos(yaw), y + reach_m * math.sin(yaw)]])
    real = KnownBox(box_name, world.box_pose(box_name), box_size_m)
    return float(distance_to_box_m(tip, real)[0])


def _drop_slipped(
    world: World, belief: Belief, name: str, size_m: tuple[float, float], perception: Perception
) -> None:
    """Let the box land a little off where it let go: forward and sideways, never into
    the robot or a known wall (then it stays where it is)."""
    assert world.robot is not None
    _, _, ryaw = world.robot.pose()
    bx, by, byaw = world.box_pose(name)
    fwd, side, dyaw = perception.slip_offset()
    fwd = abs(fwd)
    c, s = math.cos(ryaw), math.sin(ryaw)
    x, y = bx + c * fwd - s * side, by + s * fwd + c * side
    footprint = rasterize_rectangle(belief.spec, (x, y), size_m, byaw + dyaw)
    if not (footprint & belief.static).any():
        world.place_box(name, x, y, byaw + dyaw)


def pull_travel_m(poses: np.ndarray, lever_m: float) -> float:
    """Box travel along a pull path: robot travel + lever x turn [m]."""
    d = np.diff(poses, axis=0)
    turn = np.abs(np.remainder(d[:, 2] + np.pi, 2 * np.pi) - np.pi)
    return float(np.hypot(d[:, 0], d[:, 1]).sum() + lever_m * turn.sum())


def execute_realistic_removal(
    world: RealisticWorld,
    belief: Belief,
    box: KnownBox,
    stock_xy_m: tuple[float, float],
    plan: RemovalPlan,
    params: Params,
    perception: Perception,
    clock: PlanningClock,
    budget_s: float,
    on_step: Callable[[World], None] | None = None,
    goal_xy_m: tuple[float, float] | None = None,
) -> RemovalOutcome:
    """Execute a realistic removal with its retries; see the module docstring.

    Args:
        world: The realistic world.
        belief: The robot's map (the box's estimate is updated on every re-estimate).
        box: The box as estimated when the removal was planned.
        stock_xy_m: The stock pose [m].
        plan: From :func:`plan_realistic_removal`.
        params: Parameters (robot section: the realistic base's).
        perception: The estimated-state layer.
        clock: Planning clock (re-plans are charged to it).
        budget_s: Simulated time allowed [s].
        on_step: Called after every physics step.
        goal_xy_m: The episode's goal, for re-plans (see :func:`plan_realistic_removal`).
    """
    robot = world.base
    rp, sim = params.realistic, params.sim
    t0 = world.time_s
    name = box.name
    actions: list[dict[str, float | str]] = []
    attempts: list[dict[str, Any]] = []
    reach = params.robot.radius_m + sim.grasp_standoff_m
    loaded = False
    last_reason = "load_failed"

    def left() -> float:
        return budget_s - (world.time_s - t0)

    def done(success: bool, reason: str, slipped: bool = False) -> RemovalOutcome:
        if robot.holding is not None:
            robot.release()
        return RemovalOutcome(
            success,
            reason,
            world.box_pose(name),
            world.time_s - t0,
            0.0,
            actions,
            plan.task.pddl,
            attempts=attempts,
            slipped=slipped,
            loaded=loaded,
        )

    def act(label: str, start: float) -> None:
        actions.append({"action": label, "duration_s": world.time_s - start})

    for attempt in range(1, rp.max_load_attempts + 1):
        if attempt > 1:
            start = world.time_s
            x, y, yaw = perception.pose(world)
            back = np.array(
                [[x, y], [x - rp.pregrasp_m * math.cos(yaw), y - rp.pregrasp_m * math.sin(yaw)]]
            )
            drive_path(
                world,
                robot,
                perception,
                back,
                rp,
                sim,
                budget_s=left(),
                tolerance_m=0.03,
                reverse=True,
                along_track=True,
                on_step=on_step,
            )
            est = perception.box_estimate(world, name, LOOK_FRAMES)
            box = KnownBox(name, est, box.size_m)
            belief.boxes[name] = box
            x, y, _ = perception.pose(world)
            replanned = plan_realistic_removal(
                belief, box, (x, y), stock_xy_m, params, clock, goal_xy_m
            )
            act("back_off", start)
            if isinstance(replanned, str):
                # This look found no plan: the attempt is spent; look again after the next
                # back-off, until the attempts run out.
                attempts.append(
                    {"attempt": attempt, "t_s": round(world.time_s, 3), "result": replanned}
                )
                last_reason = f"replan_{replanned}"
                continue
            plan = replanned
        start = world.time_s
        result = drive_path(
            world, robot, perception, plan.nav_xy, rp, sim, budget_s=left(), on_step=on_step
        )
        if not result.reached:
            act("nav", start)
            return done(False, f"nav_to_grasp_{result.reason}")
        # Dock on what the robot sees from the pre-grasp pose (the box relative to it),
        # not on the estimate the plan was made from: the localisation has drifted since.
        fresh = KnownBox(name, perception.box_estimate(world, name, LOOK_FRAMES), box.size_m)
        gx, gy, gyaw = moved_with(plan.grasp, box.pose, fresh.pose)
        box = fresh
        belief.boxes[name] = box
        turn_to(world, robot, perception, gyaw, budget_s=left(), on_step=on_step)
        x, y, _ = perception.pose(world)
        dock = drive_path(
            world,
            robot,
            perception,
            np.array([[x, y], [gx, gy]]),
            rp,
            sim,
            budget_s=left(),
            tolerance_m=DOCK_TOLERANCE_M,
            along_track=True,
            stuck_s=3.0,
            on_step=on_step,
        )
        turn_to(
            world, robot, perception, gyaw, budget_s=left(), tolerance_rad=0.02, on_step=on_step
        )
        act("nav", start)
        start = world.time_s
        robot.arm_motion(world.step)
        miss = grasp_miss_m(world, name, box.size_m, reach)
        random_failure = perception.load_fails()
        ok = miss <= rp.grasp_tolerance_m and not random_failure
        attempts.append(
            {
                "attempt": attempt,
                "t_s": round(world.time_s, 3),
                "grasp_miss_m": round(miss, 4),
                "dock": dock.reason,
                "result": "ok" if ok else ("missed" if miss > rp.grasp_tolerance_m else "failed"),
            }
        )
        if ok:
            robot.attach(world.box_ids[name])
            loaded = True
        act("load", start)
        if left() <= 0:
            return done(False, "budget")
        if not ok:
            last_reason = "load_failed"
            continue
        # The pull, re-planned on what the robot sees now, with a drawn slip.
        start = world.time_s
        seen = KnownBox(name, perception.box_estimate(world, name, LOOK_FRAMES), box.size_m)
        here = perception.pose(world)
        pull = replan_pull(belief, seen, here, stock_xy_m, params, clock, goal_xy_m)
        if pull is None:
            pull = plan.pull
        else:
            box = seen
            gx, gy = here[0], here[1]
        lever = math.hypot(box.pose[0] - gx, box.pose[1] - gy)
        share = perception.slip_share()
        stop_after = None if share is None else share * pull_travel_m(pull.robot_poses, lever)
        result = follow_pull(
            world,
            robot,
            perception,
            pull.robot_poses,
            rp,
            sim,
            budget_s=left(),
            stop_after_m=stop_after,
            lever_m=lever,
            on_step=on_step,
        )
        act("nav", start)
        if result.reason == "slip":
            robot.release()
            _drop_slipped(world, belief, name, box.size_m, perception)
            attempts[-1]["slip_after_m"] = round(stop_after or 0.0, 3)
            return done(False, "slip", slipped=True)
        if not result.reached:
            return done(False, f"pull_{result.reason}")
        start = world.time_s
        robot.release()
        robot.arm_motion(world.step)
        act("unload", start)
        return done(True, "ok")
    return done(False, last_reason)
