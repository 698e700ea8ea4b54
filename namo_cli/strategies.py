"""NAMO strategies behind one interface: what to do when a box blocks the path.

At each detection of a movable box on its path the robot asks its strategy for a
:class:`Decision`; the episode then executes it. The strategies of the paper (IV-A.4):

* ``bypass`` (priority bypass, most classical navigation): always detour; the episode
  fails when no detour exists.
* ``removal`` (priority removal, recent NAMO work): always remove; detour when no stock
  region is found.
* ``ours``: the paper's method, the comparison of eq. (4)-(5) (:mod:`namo_cli.decision`).

The ``oracle`` (:mod:`namo_cli.oracle`) drives the episode itself instead.

Every estimate a strategy computes is planning code and is timed by the episode's
:class:`~namo_cli.timing.PlanningClock`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from scipy.ndimage import distance_transform_edt

from namo_cli.belief import Belief
from namo_cli.decision import (
    Decision,
    Detection,
    bypass_time_s,
    choose,
    removal_time_s,
)
from namo_cli.failures import Failure
from namo_cli.geometry.astar import GridPath
from namo_cli.geometry.pathmap import dilated_path
from namo_cli.removal.types import PULL_CLEARANCE_M
from namo_cli.stock.proposers import StockProposal, StockProposer
from namo_cli.stock.situation import StockSituation
from namo_cli.timing import PlanningClock

if TYPE_CHECKING:  # the cost network (torch) loads only when `ours` is built
    from namo_cli.cost.estimator import CostEstimator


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


def bypass_decision(
    detour: GridPath | None, speed_mps: float, reason: str, failure: Failure = Failure.NO_DETOUR
) -> Decision:
    """Take the detour, or fail (with ``failure``) when there is none."""
    if detour is None:
        return Decision(
            "fail", f"{reason}; no detour exists", bypass_time_s=math.inf, failure=failure
        )
    return Decision("bypass", reason, bypass_time_s=bypass_time_s(detour, speed_mps), detour=detour)


@dataclass(frozen=True)
class BypassStrategy:
    """Priority bypass: always detour."""

    name: str = "bypass"

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        return bypass_decision(plan_detour(detection, ctx), ctx.speed_mps, "priority bypass")


@dataclass(frozen=True)
class RemovalStrategy:
    """Priority removal: always remove; detour when no stock region is found."""

    name: str = "removal"

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        stock = propose_stock(detection, ctx)
        if stock is not None:
            return Decision("remove", "priority removal", stock=stock)
        return bypass_decision(
            plan_detour(detection, ctx),
            ctx.speed_mps,
            "no stock region found",
            Failure.NO_DETOUR_NO_STOCK,
        )


@dataclass(frozen=True)
class OursStrategy:
    """The paper's method (III-C): compare predicted total times, take the smaller.

    :func:`~namo_cli.decision.bypass_time_s` against
    :func:`~namo_cli.decision.removal_time_s` (infinite without a detour, or without a
    stock pose), :func:`~namo_cli.decision.choose` the smaller.

    Attributes:
        estimator: The removal-time estimator (the cost network).
    """

    estimator: CostEstimator
    name: str = "ours"

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        detour = plan_detour(detection, ctx)
        bypass_s = bypass_time_s(detour, ctx.speed_mps)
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
                removal_s = removal_time_s(
                    predicted, ctx.belief, detection, stock, ctx.robot_radius_m, ctx.speed_mps
                )
        return choose(bypass_s, removal_s, detour, stock)


def strategy_names() -> tuple[str, ...]:
    """Every strategy, by the name the CLI takes."""
    return ("bypass", "removal", "ours", "oracle")
