"""Removing one box with the holonomic base of the simple platform (paper III-D).

The task plan (:func:`~namo_cli.removal.types.task_plan_tail`) gives the action
sequence; each action is then grounded and executed in the pybullet world:

* ``nav`` to the grasp pose: A* on the known map, followed by the PID follower;
* ``load``: the arm motion (simulated time), then the pull gripper's constraint;
* ``nav`` while holding: the pull path of :mod:`namo_cli.planning.motion`, planned for
  the robot-plus-box footprint, followed pose by pose;
* ``unload``: release, then the arm motion.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from namo_cli.belief import Belief, KnownBox
from namo_cli.params import Params
from namo_cli.planning.motion import grasp_candidates, plan_pull
from namo_cli.planning.turned_pull import stock_yaw_of
from namo_cli.removal.types import PULL_CLEARANCE_M, RemovalOutcome, RemovalPlan, task_plan_tail
from namo_cli.sim.follower import follow_path
from namo_cli.sim.pose_follower import follow_pose_path
from namo_cli.sim.world import World
from namo_cli.timing import PlanningClock


def plan_box_removal(
    belief: Belief,
    box: KnownBox,
    robot_xy_m: tuple[float, float],
    robot_yaw_rad: float,
    stock_xy_m: tuple[float, float],
    params: Params,
    clock: PlanningClock,
    stock_yaw_rad: float | None = None,
) -> RemovalPlan | str:
    """Plan a removal; return the plan, or the reason none exists.

    ``stock_yaw_rad`` [rad] is the box's yaw at a turned stock pose (by default the one
    ``stock_xy_m`` carries, :func:`~namo_cli.planning.turned_pull.stock_yaw_of`; None:
    the box keeps its footprint). Planning time goes to ``clock`` (``task_plan`` and
    ``motion_plan``).
    """
    if stock_yaw_rad is None:
        stock_yaw_rad = stock_yaw_of(stock_xy_m)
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
                    stock_yaw_rad=stock_yaw_rad,
                    cache=belief.planning_cache,
                )
                if pull is not None:
                    break
            if pull is not None:
                break
        if pull is None:
            nav = nav if any_nav else None
    task = task_plan_tail(box.name, any_nav, pull is not None, clock, belief.planning_cache)
    if isinstance(task, str):
        return task
    assert nav is not None and pull is not None
    nav_xy = belief.spec.cells_to_world(nav.cells)
    nav_xy[-1] = grasp[:2]
    return RemovalPlan(grasp=grasp, nav_xy=nav_xy, pull=pull, task=task, pull_clearance_m=clearance)


def execute_removal(
    world: World,
    box: KnownBox,
    plan: RemovalPlan,
    params: Params,
    budget_s: float,
    on_step: Callable[[World], None] | None = None,
) -> RemovalOutcome:
    """Execute a planned removal in the world, step by step of the task plan.

    Args:
        world: The world (its robot is the holonomic base).
        box: The box, as known.
        plan: From :func:`plan_box_removal`.
        params: Parameters (robot, sim).
        budget_s: Simulated time allowed [s].
        on_step: Called after every physics step of the pull.
    """
    robot = world.robot
    assert robot is not None
    t0 = world.time_s
    actions: list[dict[str, float | str]] = []
    loaded = False
    lever = math.hypot(box.pose[0] - plan.grasp[0], box.pose[1] - plan.grasp[1])

    def fail(reason: str) -> RemovalOutcome:
        if robot.holding is not None:
            robot.release()
        return RemovalOutcome(
            False,
            reason,
            world.box_pose(box.name),
            world.time_s - t0,
            0.0,
            actions,
            plan.task.pddl,
            loaded=loaded,
        )

    for step in plan.task.steps:
        start = world.time_s
        left = budget_s - (world.time_s - t0)
        if step.name == "nav" and step.box is None:
            result = follow_path(world, robot, plan.nav_xy, params.robot, params.sim, budget_s=left)
            if not result.reached:
                return fail(f"nav_to_grasp_{result.reason}")
        elif step.name == "load":
            robot.arm_motion(world.step)
            robot.attach(world.box_ids[box.name])
            loaded = True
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
            robot.arm_motion(world.step)
        actions.append({"action": step.name, "duration_s": world.time_s - start})
    return RemovalOutcome(
        True,
        "ok",
        world.box_pose(box.name),
        world.time_s - t0,
        0.0,
        actions,
        plan.task.pddl,
        loaded=True,
    )
