"""The decision of the paper (III-C, eq. 4-5): bypass or remove, by predicted time to goal.

At a detection, each option's time to the goal is estimated:

* bypass time = detour length / speed (infinite when no detour exists):
  :func:`bypass_time_s`;
* removal time = predicted removal time (the removal-time estimator) + remaining path
  from the drop-off to the goal, with the box at its stock pose, / speed (infinite when
  no stock pose exists): :func:`removal_time_s`;

and :func:`choose` takes the smaller. :class:`Detection` is what the robot knows then;
:class:`Decision` what a strategy decided, with the estimates it decided on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.failures import Failure
from namo_cli.geometry.astar import GridPath
from namo_cli.geometry.grid import GridSpec
from namo_cli.planning.motion import grasp_pose
from namo_cli.stock.proposers import StockProposal

Action = Literal["bypass", "remove", "fail"]


@dataclass(frozen=True, eq=False)
class Detection:
    """The situation when a box is detected on the path.

    Attributes:
        box: The detected box (pose as estimated).
        robot_xy_m: Robot position [m].
        goal_xy_m: Goal position [m].
        path: The current path to the goal, which the box blocks.
        visible: ``(H, W) bool`` lidar-visible free space from the robot, the box's own
            footprint counted clear.
        robot_yaw_rad: Robot heading [rad].
    """

    box: KnownBox
    robot_xy_m: tuple[float, float]
    goal_xy_m: tuple[float, float]
    path: GridPath
    visible: np.ndarray
    robot_yaw_rad: float = 0.0


@dataclass(frozen=True, eq=False)
class Decision:
    """What a strategy decided, and the estimates it decided on.

    Attributes:
        action: ``bypass``, ``remove`` or ``fail`` (no option left).
        reason: Why, in a few words (recorded in the episode).
        bypass_time_s: Estimated time to goal along the detour [s]; ``inf`` when no
            detour exists; ``nan`` when not estimated.
        removal_time_s: Estimated time to goal by removal [s]; ``nan`` when not estimated.
        detour: The detour path, when computed.
        stock: The stock pose, when proposed.
        failure: Why, when the action is ``fail``.
        parts: The estimates' parts (detour length and time, predicted removal time,
            remaining length and time, turn time...), recorded with the decision.
        plan: The removal plan made while deciding, executed as it is when removing.
    """

    action: Action
    reason: str
    bypass_time_s: float = math.nan
    removal_time_s: float = math.nan
    detour: GridPath | None = None
    stock: StockProposal | None = None
    failure: Failure | None = None
    parts: dict[str, float] = field(default_factory=dict)
    plan: Any = None


def bypass_time_s(detour: GridPath | None, speed_mps: float) -> float:
    """Eq. (4): the detour's length over the cruise speed [s]; ``inf`` without a detour."""
    return math.inf if detour is None else detour.length_m / speed_mps


def removal_time_s(
    predicted_removal_s: float,
    belief: Belief,
    detection: Detection,
    stock: StockProposal,
    robot_radius_m: float,
    speed_mps: float,
    parts: dict[str, float] | None = None,
    traverse_s: Any = None,
    rest_cost_s: Any = None,
    drop_xy_m: tuple[float, float] | None = None,
) -> float:
    """Eq. (5): predicted removal time + the rest of the way from the drop-off [s].

    ``belief`` is the map the robot will re-plan with (its own clearance, the same the
    planner keeps after the removal); ``traverse_s`` (path -> [s]) times the rest like a
    detour when given (turns of a differential drive), else length / speed. ``parts``,
    when given, receives the terms.

    The rest is the shortest path from where the robot stands after unloading
    (:func:`drop_off_xy`) to the goal with the box at its stock pose; when no grid plan
    squeezes past the stored box (the translated drop-off can land beyond a wall when the
    pull turns, and the proposer's test may say it fits where the grid does not), the rest
    of the current path from the box on.

    ``rest_cost_s``, when given, times the planned rest instead, as
    ``rest_cost_s(belief_with_the_box_placed, path, drop_off_xy)`` [s] (the boxes in view
    on it counted: :mod:`namo_cli.boxes_in_view`). ``drop_xy_m``, when given, is the
    drop-off instead of :func:`drop_off_xy`'s (the end of the removal's planned pull).
    """
    box = detection.box
    drop = drop_off_xy(detection, stock, robot_radius_m) if drop_xy_m is None else drop_xy_m
    # A turned stock pose (stock.turned) puts the box down turned.
    yaw = box.pose[2] if stock.yaw_rad is None else stock.yaw_rad
    placed = KnownBox(box.name, (stock.x_m, stock.y_m, yaw), box.size_m)
    trial = belief.with_box(placed)
    path = trial.plan(drop, detection.goal_xy_m)
    rest = math.inf if path is None else path.length_m
    rest_time = math.inf if path is None or traverse_s is None else traverse_s(path)
    if path is not None and rest_cost_s is not None:
        rest_time = rest_cost_s(trial, path, drop)
    if math.isinf(rest):
        rest = path_after_m(detection.path, box, belief.spec)
    if math.isinf(rest_time):
        rest_time = rest / speed_mps
    if parts is not None:
        parts.update(
            predicted_removal_s=predicted_removal_s,
            rest_length_m=rest,
            rest_time_s=rest_time,
            rest_planned=float(path is not None),
            drop_off_x_m=drop[0],
            drop_off_y_m=drop[1],
        )
    return predicted_removal_s + rest_time


def drop_off_xy(
    detection: Detection, stock: StockProposal, robot_radius_m: float
) -> tuple[float, float]:
    """Where the robot will stand after unloading: the stock pose minus the grasp offset.

    The pull keeps the box at its grasp offset from the robot; translating box and
    robot together gives the drop-off (a turn during the pull moves it, by at most the
    offset's length).
    """
    box = detection.box
    gx, gy, _ = grasp_pose(box.pose, box.size_m, detection.robot_xy_m, robot_radius_m, 0.0)
    return (stock.x_m + gx - box.pose[0], stock.y_m + gy - box.pose[1])


def path_after_m(path: GridPath, box: KnownBox, spec: GridSpec) -> float:
    """Length [m] of ``path`` from its cell nearest the box to its end."""
    xy = spec.cells_to_world(path.cells)
    k = int(np.argmin(np.hypot(xy[:, 0] - box.pose[0], xy[:, 1] - box.pose[1])))
    return float(np.hypot(*np.diff(xy[k:], axis=0).T).sum()) if k < len(xy) - 1 else 0.0


def choose(
    bypass_s: float,
    removal_s: float,
    detour: GridPath | None,
    stock: StockProposal | None,
    parts: dict[str, float] | None = None,
    plan: Any = None,
) -> Decision:
    """The decision of III-C from the two estimates (ties go to bypass: no interaction)."""
    parts = {} if parts is None else parts
    if math.isinf(bypass_s) and math.isinf(removal_s):
        return Decision(
            "fail",
            "neither a detour nor a stock region",
            bypass_s,
            removal_s,
            failure=Failure.NO_DETOUR_NO_STOCK,
            parts=parts,
        )
    if removal_s < bypass_s:
        return Decision(
            "remove",
            "removal predicted faster",
            bypass_s,
            removal_s,
            detour,
            stock,
            parts=parts,
            plan=plan,
        )
    return Decision(
        "bypass", "bypass predicted faster", bypass_s, removal_s, detour, stock, parts=parts
    )
