"""NAMO strategies behind one interface: what to do when a box blocks the path.

At each detection of a movable box on its path the robot asks its strategy for a
:class:`Decision`; the episode then executes it. The strategies of the paper (IV-A.4):

* ``bypass`` (priority bypass, most classical navigation): always detour; the episode
  fails when no detour exists.
* ``removal`` (priority removal, recent NAMO work): always remove; detour when no stock
  region is found.
* ``ours`` and ``oracle`` plug into the same interface (issue #6).

Every estimate a strategy computes is planning code and is timed by the episode's
:class:`~namo_cli.timing.PlanningClock`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
from scipy.ndimage import distance_transform_edt

from namo_cli.belief import Belief, KnownBox
from namo_cli.geometry.astar import GridPath
from namo_cli.geometry.pathmap import dilated_path
from namo_cli.interaction import PULL_CLEARANCE_M
from namo_cli.stock.proposers import StockProposal, StockProposer
from namo_cli.stock.situation import StockSituation
from namo_cli.timing import PlanningClock

if TYPE_CHECKING:  # the cost network (torch) loads only when `ours` is built
    from namo_cli.cost.estimator import CostEstimator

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
    """

    box: KnownBox
    robot_xy_m: tuple[float, float]
    goal_xy_m: tuple[float, float]
    path: GridPath
    visible: np.ndarray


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
    """

    action: Action
    reason: str
    bypass_time_s: float = math.nan
    removal_time_s: float = math.nan
    detour: GridPath | None = None
    stock: StockProposal | None = None


@dataclass
class StrategyContext:
    """What strategies may use: the robot's map, the clock, the proposer, the speed."""

    belief: Belief
    clock: PlanningClock
    proposer: StockProposer
    social_cost: np.ndarray
    speed_mps: float
    robot_radius_m: float


class Strategy(Protocol):
    """Decides, at a detection, between bypass and removal."""

    name: str

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        """The decision for this detection."""
        ...


def plan_detour(detection: Detection, ctx: StrategyContext) -> GridPath | None:
    """Shortest path to the goal with the detected box (and all known ones) as obstacles."""
    with ctx.clock.measure("detour"):
        avoid = ctx.belief.avoid | {detection.box.name}
        return ctx.belief.plan(detection.robot_xy_m, detection.goal_xy_m, boxes=avoid)


def propose_stock(detection: Detection, ctx: StrategyContext) -> StockProposal | None:
    """The configured proposer's stock pose for the detected box (timed)."""
    with ctx.clock.measure("stock_proposal"):
        situation = stock_situation(detection, ctx)
        return ctx.proposer.propose(situation)


def stock_situation(detection: Detection, ctx: StrategyContext) -> StockSituation:
    """The stock-region situation of a detection (visibility, dilated path, box)."""
    spec = ctx.belief.spec
    # A stock pose keeps the pull's clearance from walls and unseen space: a box set
    # down flush against a wall cannot be pulled there without scraping it.
    clear = distance_transform_edt(detection.visible) * spec.resolution_m > PULL_CLEARANCE_M
    return StockSituation(
        spec=spec,
        visible=detection.visible & clear,
        # The planner's clearance, not the bare radius: a stock pose that leaves exactly
        # the robot's width would make the planner detour round it.
        path_dilated=dilated_path(
            spec, detection.path.cells, ctx.robot_radius_m + ctx.belief.margin_m
        ),
        box_pose=detection.box.pose,
        box_size_m=detection.box.size_m,
        social_cost=ctx.social_cost,
        robot_xy_m=detection.robot_xy_m,
    )


def _bypass_decision(detour: GridPath | None, speed_mps: float, reason: str) -> Decision:
    if detour is None:
        return Decision("fail", f"{reason}; no detour exists", bypass_time_s=math.inf)
    return Decision("bypass", reason, bypass_time_s=detour.length_m / speed_mps, detour=detour)


@dataclass(frozen=True)
class BypassStrategy:
    """Priority bypass: always detour."""

    name: str = "bypass"

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        return _bypass_decision(plan_detour(detection, ctx), ctx.speed_mps, "priority bypass")


@dataclass(frozen=True)
class RemovalStrategy:
    """Priority removal: always remove; detour when no stock region is found."""

    name: str = "removal"

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        stock = propose_stock(detection, ctx)
        if stock is not None:
            return Decision("remove", "priority removal", stock=stock)
        return _bypass_decision(plan_detour(detection, ctx), ctx.speed_mps, "no stock region found")


def drop_off_xy(
    detection: Detection, stock: StockProposal, ctx: StrategyContext
) -> tuple[float, float]:
    """Where the robot will stand after unloading: the stock pose minus the grasp offset.

    The pull keeps the box at its grasp offset from the robot; translating box and
    robot together gives the drop-off (a turn during the pull moves it, by at most the
    offset's length).
    """
    from namo_cli.planning.motion import grasp_pose

    box = detection.box
    gx, gy, _ = grasp_pose(box.pose, box.size_m, detection.robot_xy_m, ctx.robot_radius_m, 0.0)
    return (stock.x_m + gx - box.pose[0], stock.y_m + gy - box.pose[1])


@dataclass(frozen=True)
class OursStrategy:
    """The paper's method (III-C): compare predicted total times, take the smaller.

    bypass time = detour length / speed (infinite without a detour);
    removal time = predicted removal time (cost network) for the proposer's stock pose +
    remaining path from the drop-off to the goal / speed (infinite without a stock pose).

    Attributes:
        estimator: The removal-time estimator (the cost network).
    """

    estimator: CostEstimator
    name: str = "ours"

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        detour = plan_detour(detection, ctx)
        bypass_s = math.inf if detour is None else detour.length_m / ctx.speed_mps
        stock = propose_stock(detection, ctx)
        removal_s = math.inf
        if stock is not None:
            with ctx.clock.measure("cost_estimation"):
                box = detection.box
                predicted = self.estimator.predict_s(
                    ctx.belief.static,
                    ctx.belief.spec,
                    detection.robot_xy_m,
                    box.pose,
                    box.size_m,
                    (stock.x_m, stock.y_m),
                )
                drop = drop_off_xy(detection, stock, ctx)
                placed = KnownBox(box.name, (stock.x_m, stock.y_m, box.pose[2]), box.size_m)
                rest = _remaining_length_m(ctx.belief, placed, drop, detection.goal_xy_m)
                if math.isinf(rest):
                    # The translated drop-off can land beyond a wall when the pull turns, and
                    # a grid plan may not squeeze past the stored box where the proposer's
                    # test says it fits: the rest of the current path, from the box on.
                    rest = _path_after_m(detection.path, box, ctx.belief.spec)
                removal_s = predicted + rest / ctx.speed_mps
        return choose(bypass_s, removal_s, detour, stock)


def _path_after_m(path: GridPath, box: KnownBox, spec: Any) -> float:
    """Length [m] of ``path`` from its cell nearest the box to its end."""
    xy = spec.cells_to_world(path.cells)
    k = int(np.argmin(np.hypot(xy[:, 0] - box.pose[0], xy[:, 1] - box.pose[1])))
    return float(np.hypot(*np.diff(xy[k:], axis=0).T).sum()) if k < len(xy) - 1 else 0.0


def _remaining_length_m(
    belief: Belief, placed: KnownBox, start_xy: tuple[float, float], goal_xy: tuple[float, float]
) -> float:
    """Shortest path length [m] from ``start_xy`` to the goal with the box at its stock pose."""
    trial = Belief(belief.spec, belief.static, belief.robot_radius_m, belief.margin_m)
    trial.boxes = {**belief.boxes, placed.name: placed}
    trial.avoid = set(belief.avoid) | {placed.name}
    path = trial.plan(start_xy, goal_xy)
    return math.inf if path is None else path.length_m


def choose(
    bypass_s: float,
    removal_s: float,
    detour: GridPath | None,
    stock: StockProposal | None,
) -> Decision:
    """The decision of III-C from the two estimates (ties go to bypass: no interaction)."""
    if math.isinf(bypass_s) and math.isinf(removal_s):
        return Decision("fail", "neither a detour nor a stock region", bypass_s, removal_s)
    if removal_s < bypass_s:
        return Decision("remove", "removal predicted faster", bypass_s, removal_s, detour, stock)
    return Decision("bypass", "bypass predicted faster", bypass_s, removal_s, detour, stock)


def strategy_names() -> tuple[str, ...]:
    """Every strategy, by the name the CLI takes."""
    return ("bypass", "removal", "ours", "oracle")
