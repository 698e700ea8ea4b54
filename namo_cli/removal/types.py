"""What every removal executor shares: the plan, the outcome and the task-plan tail.

The task planner (PDDL: ``nav``, ``load``, ``unload``) gives the action sequence once the
motion planner has said whether a grasp is reachable and a pull to the stock pose exists;
:func:`task_plan_tail` is that last step, the same for every base. A removal that cannot
be planned comes back as the reason (a string); one that fails in execution comes back
with ``success=False`` and its reason: the episode reports it, never hides it.
"""

from __future__ import annotations

from collections.abc import MutableMapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from namo_cli.planning.motion import PullPlan
from namo_cli.planning.task import TaskPlan, TaskPlanningError, plan_removal
from namo_cli.timing import PlanningClock

#: Clearance of the robot-plus-box footprint from obstacles along a pull [m].
PULL_CLEARANCE_M = 0.03


@dataclass(frozen=True, eq=False)
class RemovalPlan:
    """A removal, planned: grasp pose, the nav path to it, the pull path, the task plan.

    Attributes:
        grasp: Robot pose at the grasp ``(x [m], y [m], yaw [rad])``.
        nav_xy: ``(N, 2)`` path to the grasp (to the pre-grasp pose for the
            differential drive, which docks the last part straight in) [m].
        pull: The pull path of robot and box.
        task: The task plan.
        pull_clearance_m: The clearance the pull keeps from obstacles [m]: 0 for a flush
            pull (it may scrape); None for a planner without a clearance rule.
    """

    grasp: tuple[float, float, float]
    nav_xy: np.ndarray
    pull: PullPlan
    task: TaskPlan
    pull_clearance_m: float | None = None


@dataclass
class RemovalOutcome:
    """How a removal went.

    Attributes:
        success: The box rests at (about) its stock pose and the hand is empty.
        reason: ``ok`` or what failed (``grasp_unreachable``, ``no_pull_path``, ``slip``...).
        box_final: The box's true pose after the attempt ``(x, y, yaw)``.
        execution_s: Simulated time the removal took [s].
        planning_s: Wall-clock planning time of the removal [s].
        actions: The executed actions with their simulated durations.
        task_plan: The task plan's ground actions.
        attempts: One entry per load attempt (time, gripper miss [m], result); empty for
            a base whose load cannot fail.
        slipped: The box slipped off during the pull (``reason == "slip"``).
        loaded: The box was attached at some point (a failure after it displaced the box).
    """

    success: bool
    reason: str
    box_final: tuple[float, float, float]
    execution_s: float = 0.0
    planning_s: float = 0.0
    actions: list[dict[str, float | str]] = field(default_factory=list)
    task_plan: tuple[str, ...] = ()
    attempts: list[dict[str, Any]] = field(default_factory=list)
    slipped: bool = False
    loaded: bool = False


def task_plan_tail(
    box_name: str,
    reachable: bool,
    pulled: bool,
    clock: PlanningClock,
    cache: MutableMapping | None = None,
) -> TaskPlan | str:
    """The task plan once motion planning has run, or why none exists (timed as ``task_plan``).

    Args:
        box_name: The box to remove.
        reachable: A grasp pose of the box can be reached.
        pulled: A pull from such a grasp to the stock pose exists.
        clock: Planning clock.
        cache: Plans already made (e.g. the belief's ``planning_cache``): the symbolic
            problem is the same for every stock pose tried, so it is solved once; a
            lookup is timed like a plan.
    """
    key = ("task_plan", box_name, reachable, pulled)
    with clock.measure("task_plan"):
        if cache is not None and key in cache:
            return cache[key]
        try:
            plan: TaskPlan | str = plan_removal(
                [box_name],
                no_grasp=[] if reachable else [box_name],
                no_stock=[] if pulled else [box_name],
            )
        except TaskPlanningError:
            plan = "grasp_unreachable" if not reachable else "no_pull_path"
        if cache is not None:
            cache[key] = plan
        return plan
