"""Planning a removal for the differential drive, on estimates (the realistic platform).

The holonomic plan (task plan + A* nav + lattice pull, :mod:`namo_cli.removal.holonomic`)
made for a base that cannot sidestep and for a box it only estimates:

* every face of the estimated box is a candidate grasp, at its middle and a quarter of
  the smaller side to either side, the face toward the robot first; the first whose
  approach, grasp and pull are feasible is used (the simple tier tries one grasp);
* the approach is local (the paper plans the interaction locally, III-D): a grasp
  reached only by a long way round is not taken;
* ``nav`` ends at a pre-grasp pose ``realistic.pregrasp_m`` behind the grasp (nearer if
  that is not free), from where the base turns to the box and docks straight in;
* the pull is planned on the non-holonomic lattice (drive along the heading, forward or
  reverse, turn in place) and must end where the robot can still reach its goal past
  the box at the stock pose (:func:`exit_cells`): a pull that pushes the box into a
  recess ahead of the robot would shut it in.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.ndimage import distance_transform_edt, label

from namo_cli.belief import Belief, KnownBox
from namo_cli.params import Params
from namo_cli.planning.motion import PullPlan, grasp_candidates, plan_pull
from namo_cli.planning.turned_pull import stock_yaw_of
from namo_cli.removal.types import RemovalPlan, task_plan_tail
from namo_cli.timing import PlanningClock

#: A grasp whose approach is longer than this (and than 3x the straight line) is not local [m].
LOCAL_NAV_M = 4.0


def plan_realistic_removal(
    belief: Belief,
    box: KnownBox,
    robot_xy_m: tuple[float, float],
    stock_xy_m: tuple[float, float],
    params: Params,
    clock: PlanningClock,
    goal_xy_m: tuple[float, float] | None = None,
    stock_yaw_rad: float | None = None,
) -> RemovalPlan | str:
    """Plan a removal for the differential drive; the plan, or why none exists.

    ``stock_yaw_rad`` [rad]: the box's yaw at a turned stock pose (by default the one
    ``stock_xy_m`` carries, :func:`~namo_cli.planning.turned_pull.stock_yaw_of`; None:
    its own footprint).

    ``nav_xy`` of the plan ends at the pre-grasp pose; the docking drive covers the last
    ``realistic.pregrasp_m`` to ``grasp``. With ``goal_xy_m`` the pull must end where
    the robot can still reach that goal past the box at its stock pose (a pull that
    pushes the box into a recess ahead of the robot would shut it in). Planning time
    goes to ``clock``.
    """
    if stock_yaw_rad is None:
        stock_yaw_rad = stock_yaw_of(stock_xy_m)
    rp = params.realistic
    radius = params.robot.radius_m
    chosen: tuple[tuple[float, float, float], np.ndarray, Any] | None = None
    reachable = False
    with clock.measure("motion_plan"):
        free_all = belief.free(belief.all_except())
        # The grasp itself touches the box: check it against everything else.
        free_rest = belief.free(belief.all_except(box.name))
        obstacles = belief.obstacles(belief.all_except(box.name))
        spec = belief.spec
        end_ok = None
        if goal_xy_m is not None:
            end_ok = exit_cells(
                belief, box, stock_xy_m, goal_xy_m, rp.decision_margin_m / 2, stock_yaw_rad
            )
        # Off the face's middle by at most a quarter of the smaller side.
        side = min(box.size_m) / 4.0
        for grasp in grasp_candidates(
            box.pose,
            box.size_m,
            robot_xy_m,
            radius,
            params.sim.grasp_standoff_m,
            (0.0, -side, side),
        ):
            g_rc = spec.world_to_cell(grasp[0], grasp[1])
            if not spec.contains(*g_rc) or not free_rest[g_rc]:
                continue
            pre = _pregrasp(grasp, rp.pregrasp_m, free_all, belief)
            if pre is None:
                continue
            nav = belief.plan(robot_xy_m, pre, boxes=belief.all_except())
            # The paper plans the interaction locally (III-D): a grasp reached only by a
            # long way round is not this removal's.
            straight = math.hypot(pre[0] - robot_xy_m[0], pre[1] - robot_xy_m[1])
            if nav is None or nav.length_m > max(LOCAL_NAV_M, 3.0 * straight):
                continue
            reachable = True
            pull = plan_pull(
                obstacles,
                spec,
                grasp[:2],
                grasp[2],
                box.pose,
                box.size_m,
                stock_xy_m,
                radius,
                nonholonomic=True,
                end_ok=end_ok,
                stock_yaw_rad=stock_yaw_rad,
                cache=belief.planning_cache,
            )
            if pull is None:
                continue
            nav_xy = spec.cells_to_world(nav.cells)
            nav_xy[-1] = pre
            chosen = (grasp, nav_xy, pull)
            break
    task = task_plan_tail(box.name, reachable, chosen is not None, clock, belief.planning_cache)
    if isinstance(task, str):
        return task
    assert chosen is not None
    grasp, nav_xy, pull = chosen
    return RemovalPlan(grasp=grasp, nav_xy=nav_xy, pull=pull, task=task)


def replan_pull(
    belief: Belief,
    box: KnownBox,
    robot_pose: tuple[float, float, float],
    stock_xy_m: tuple[float, float],
    params: Params,
    clock: PlanningClock,
    goal_xy_m: tuple[float, float] | None = None,
    stock_yaw_rad: float | None = None,
) -> PullPlan | None:
    """The pull from where robot and box are now (after the load), or None.

    ``stock_yaw_rad``: as for :func:`plan_realistic_removal`.

    Loaded, the robot sees the box right in front of its gripper: planning the pull
    again from this estimate (rather than the one the grasp was planned on) puts the box
    down where the stock pose is, not a docking error away.
    """
    if stock_yaw_rad is None:
        stock_yaw_rad = stock_yaw_of(stock_xy_m)
    with clock.measure("motion_plan"):
        end_ok = None
        if goal_xy_m is not None:
            end_ok = exit_cells(
                belief,
                box,
                stock_xy_m,
                goal_xy_m,
                params.realistic.decision_margin_m / 2,
                stock_yaw_rad,
            )
        return plan_pull(
            belief.obstacles(belief.all_except(box.name)),
            belief.spec,
            robot_pose[:2],
            robot_pose[2],
            box.pose,
            box.size_m,
            stock_xy_m,
            params.robot.radius_m,
            nonholonomic=True,
            end_ok=end_ok,
            stock_yaw_rad=stock_yaw_rad,
            cache=belief.planning_cache,
        )


def moved_with(
    pose: tuple[float, float, float],
    old_box: tuple[float, float, float],
    new_box: tuple[float, float, float],
) -> tuple[float, float, float]:
    """``pose`` carried rigidly with the box from ``old_box`` to ``new_box`` (same face,
    same offset along it)."""
    c, s = math.cos(old_box[2]), math.sin(old_box[2])
    dx, dy = pose[0] - old_box[0], pose[1] - old_box[1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    turn = new_box[2] - old_box[2]
    c2, s2 = math.cos(new_box[2]), math.sin(new_box[2])
    x = new_box[0] + c2 * lx - s2 * ly
    y = new_box[1] + s2 * lx + c2 * ly
    return (x, y, math.remainder(pose[2] + turn, 2.0 * math.pi))


def exit_cells(
    belief: Belief,
    box: KnownBox,
    stock_xy_m: tuple[float, float],
    goal_xy_m: tuple[float, float],
    extra_margin_m: float,
    stock_yaw_rad: float | None = None,
) -> np.ndarray | None:
    """``(H, W) bool``: where the robot may stand after the pull and still reach the goal.

    The free space's connected part holding the goal, with the decided boxes and the box
    at its stock pose as obstacles, that box grown by ``extra_margin_m`` on each side (it
    will be put down a few cm off), widened by the planner's clearance (the robot stands
    beside the box it just put down); ``None`` when the goal itself is not free (no
    constraint then). ``stock_yaw_rad``: the box's yaw there (None: its own) [rad].
    """
    spec = belief.spec
    yaw = box.pose[2] if stock_yaw_rad is None else stock_yaw_rad
    grown = (box.size_m[0] + 2.0 * extra_margin_m, box.size_m[1] + 2.0 * extra_margin_m)
    placed = KnownBox(box.name, (stock_xy_m[0], stock_xy_m[1], yaw), grown)
    margin = belief.margin_m
    trial = belief.with_box(placed)
    free = trial.free(trial.avoid)
    g = spec.world_to_cell(*goal_xy_m)
    if not spec.contains(*g) or not free[g]:
        return None
    labels, _ = label(free, structure=np.ones((3, 3), dtype=bool))
    part = labels == labels[g]
    reach_m = margin + 2.0 * spec.resolution_m
    return distance_transform_edt(~part) * spec.resolution_m <= reach_m


def _pregrasp(
    grasp: tuple[float, float, float], back_m: float, free: np.ndarray, belief: Belief
) -> tuple[float, float] | None:
    """The point ``back_m`` behind the grasp pose (shorter if that is not free), or None.

    At worst the grasp pose itself: the robot gets there along its path and turns in
    place to face the box (a disc turns in its own footprint).
    """
    spec = belief.spec
    for frac in (1.0, 0.75, 0.5, 0.25, 0.0):
        d = back_m * frac
        x = grasp[0] - d * math.cos(grasp[2])
        y = grasp[1] - d * math.sin(grasp[2])
        rc = spec.world_to_cell(x, y)
        if spec.contains(*rc) and free[rc]:
            return (x, y)
    return None
