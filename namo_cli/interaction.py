"""Interaction planning and execution: removing one box (paper III-D).

The task planner (PDDL: ``nav``, ``load``, ``unload``) gives the action sequence; each
action is then grounded and executed in the pybullet world:

* ``nav`` to the grasp pose: A* on the known map, followed by the PID follower;
* ``load``: the arm motion (simulated time), then the pull gripper's constraint;
* ``nav`` while holding: the pull path of :mod:`namo_cli.planning.motion`, planned for
  the robot-plus-box footprint, followed pose by pose;
* ``unload``: release, then the arm motion.

A removal that cannot be planned or executed comes back with ``success=False`` and
its reason: the episode reports it, never hides it.

``tier="realistic"`` routes both functions to :mod:`namo_cli.realistic.planning` and
:mod:`namo_cli.realistic.removal` (the differential drive: docking, non-holonomic pull,
retried loads, slips), with the same
call shape; :func:`namo_cli.realistic.removal.run_realistic_removal` does plan, world
and execution in one call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.params import Params
from namo_cli.planning.motion import PullPlan, grasp_candidates, plan_pull
from namo_cli.planning.task import TaskPlan, TaskPlanningError, plan_removal
from namo_cli.sim.follower import follow_path
from namo_cli.sim.pose_follower import follow_pose_path
from namo_cli.sim.world import World
from namo_cli.timing import PlanningClock

#: Clearance of the robot-plus-box footprint from obstacles along a pull [m].
PULL_CLEARANCE_M = 0.03


@dataclass
class RemovalOutcome:
    """How a removal went.

    Attributes:
        success: The box rests at (about) its stock pose and the hand is empty.
        reason: ``ok`` or what failed (``grasp_unreachable``, ``no_pull_path``, ...).
        box_final: The box's pose after the attempt ``(x, y, yaw)``.
        execution_s: Simulated time the removal took [s].
        planning_s: Wall-clock planning time of the removal [s].
        actions: The executed actions with their simulated durations.
        task_plan: The task plan's ground actions.
    """

    success: bool
    reason: str
    box_final: tuple[float, float, float]
    execution_s: float = 0.0
    planning_s: float = 0.0
    actions: list[dict[str, float | str]] = field(default_factory=list)
    task_plan: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class RealisticContext:
    """What a realistic-tier removal needs beyond the simple one's arguments.

    Attributes:
        belief: The robot's map (re-estimates of the box are written to it).
        perception: The estimated-state layer (:class:`namo_cli.realistic.noise.Perception`).
        clock: The planning clock (re-plans after a failed load are charged to it).
        stock_xy_m: The stock pose [m].
        goal_xy_m: The goal the robot must still reach after the pull, or None.
    """

    belief: Belief
    perception: Any
    clock: PlanningClock
    stock_xy_m: tuple[float, float]
    goal_xy_m: tuple[float, float] | None = None


@dataclass(frozen=True, eq=False)
class RemovalPlan:
    """A removal, planned: grasp pose, the nav path to it, the pull path, the task plan."""

    grasp: tuple[float, float, float]
    nav_xy: np.ndarray
    pull: PullPlan
    task: TaskPlan


def plan_box_removal(
    belief: Belief,
    box: KnownBox,
    robot_xy_m: tuple[float, float],
    robot_yaw_rad: float,
    stock_xy_m: tuple[float, float],
    params: Params,
    clock: PlanningClock,
    *,
    tier: str = "simple",
    goal_xy_m: tuple[float, float] | None = None,
) -> RemovalPlan | str:
    """Plan a removal; return the plan, or the reason none exists.

    Planning time goes to ``clock`` (``task_plan`` and ``motion_plan``). ``tier`` and
    ``goal_xy_m``: see :func:`namo_cli.realistic.planning.plan_realistic_removal` (the
    robot's yaw is then its grasp heading, not ``robot_yaw_rad``).
    """
    if tier == "realistic":
        from namo_cli.realistic.diffdrive import realistic_params
        from namo_cli.realistic.planning import plan_realistic_removal

        return plan_realistic_removal(
            belief, box, robot_xy_m, stock_xy_m, realistic_params(params), clock, goal_xy_m
        )
    candidates = grasp_candidates(
        box.pose, box.size_m, robot_xy_m, params.robot.radius_m, params.sim.grasp_standoff_m
    )
    nav = pull = None
    any_nav = False
    with clock.measure("motion_plan"):
        obstacles = belief.obstacles(belief.all_except(box.name))
        # The face toward the robot first; another face when that one cannot be reached
        # or leads to no pull (a wall beside the box, a corner).
        for grasp in candidates:
            nav = belief.plan(robot_xy_m, grasp[:2], boxes=belief.all_except())
            if nav is None:
                continue
            any_nav = True
            # With clearance where there is room; flush (it may scrape) where there is not,
            # e.g. along a 1 m corridor.
            for clearance in (PULL_CLEARANCE_M, 0.0):
                pull = plan_pull(
                    obstacles,
                    belief.spec,
                    grasp[:2],
                    robot_yaw_rad,
                    box.pose,
                    box.size_m,
                    stock_xy_m,
                    params.robot.radius_m,
                    clearance_m=clearance,
                )
                if pull is not None:
                    break
            if pull is not None:
                break
        if pull is None:
            nav = nav if any_nav else None
    with clock.measure("task_plan"):
        try:
            task = plan_removal(
                [box.name],
                no_grasp=[box.name] if nav is None else [],
                no_stock=[box.name] if pull is None else [],
            )
        except TaskPlanningError:
            return "grasp_unreachable" if not any_nav else "no_pull_path"
    assert nav is not None and pull is not None
    nav_xy = belief.spec.cells_to_world(nav.cells)
    nav_xy[-1] = grasp[:2]
    return RemovalPlan(grasp=grasp, nav_xy=nav_xy, pull=pull, task=task)


def execute_removal(
    world: World,
    box: KnownBox,
    plan: RemovalPlan,
    params: Params,
    budget_s: float,
    on_step: Callable[[World], None] | None = None,
    *,
    tier: str = "simple",
    realistic: RealisticContext | None = None,
) -> RemovalOutcome:
    """Execute a planned removal in the world, step by step of the task plan.

    ``tier="realistic"`` needs ``realistic`` (the robot's belief, estimate layer, clock,
    stock pose) and a :class:`~namo_cli.realistic.diffdrive.RealisticWorld`; it returns
    a :class:`~namo_cli.realistic.removal.RealisticRemovalOutcome` (every load attempt).
    """
    if tier == "realistic":
        from namo_cli.realistic.diffdrive import RealisticWorld, realistic_params
        from namo_cli.realistic.removal import execute_realistic_removal

        if realistic is None or not isinstance(world, RealisticWorld):
            raise ValueError("the realistic tier needs a RealisticWorld and a RealisticContext")
        return execute_realistic_removal(
            world,
            realistic.belief,
            box,
            realistic.stock_xy_m,
            plan,
            realistic_params(params),
            realistic.perception,
            realistic.clock,
            budget_s,
            on_step,
            realistic.goal_xy_m,
        )
    robot = world.robot
    assert robot is not None
    t0 = world.time_s
    actions: list[dict[str, float | str]] = []
    lever = math.hypot(box.pose[0] - plan.grasp[0], box.pose[1] - plan.grasp[1])

    def fail(reason: str) -> RemovalOutcome:
        if robot.holding is not None:
            robot.release()
        return RemovalOutcome(
            False, reason, world.box_pose(box.name), world.time_s - t0, 0.0, actions, plan.task.pddl
        )

    for step in plan.task.steps:
        start = world.time_s
        left = budget_s - (world.time_s - t0)
        if step.name == "nav" and step.box is None:
            result = follow_path(world, robot, plan.nav_xy, params.robot, params.sim, budget_s=left)
            if not result.reached:
                return fail(f"nav_to_grasp_{result.reason}")
        elif step.name == "load":
            robot.arm_motion(world)
            robot.attach(world.box_ids[box.name])
        elif step.name == "nav":
            result = follow_pose_path(
                world,
                robot,
                plan.pull.robot_poses,
                lever,
                params.robot,
                params.sim,
                budget_s=left,
                on_step=on_step,
            )
            if not result.reached:
                return fail(f"pull_{result.reason}")
        elif step.name == "unload":
            robot.release()
            robot.arm_motion(world)
        actions.append({"action": step.name, "duration_s": world.time_s - start})
    return RemovalOutcome(
        True, "ok", world.box_pose(box.name), world.time_s - t0, 0.0, actions, plan.task.pddl
    )
