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
from typing import Literal, Protocol

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.geometry.astar import GridPath
from namo_cli.geometry.pathmap import dilated_path
from namo_cli.stock.proposers import StockProposal, StockProposer
from namo_cli.stock.situation import StockSituation
from namo_cli.timing import PlanningClock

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
    return StockSituation(
        spec=spec,
        visible=detection.visible,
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


#: The strategies built so far, by name.
STRATEGIES: dict[str, type] = {"bypass": BypassStrategy, "removal": RemovalStrategy}
