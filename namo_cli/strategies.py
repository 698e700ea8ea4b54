"""NAMO strategies behind one interface: what to do when a box blocks the path.

At each detection of a movable box on its path the robot asks its strategy for a
:class:`Decision`; the episode then executes it. The strategies of the paper (IV-A.4):

* ``bypass`` (priority bypass, most classical navigation): always detour; the episode
  fails when no detour exists.
* ``removal`` (priority removal, recent NAMO work): always remove; detour when no stock
  region is found.
* ``ours``: the paper's method, the comparison of eq. (4)-(5) (:mod:`namo_cli.decision`).

Beyond the paper, ``detour_first`` is namosim's agent: detour, and remove only when no
detour exists.

The ``oracle`` (:mod:`namo_cli.oracle`) drives the episode itself instead.

Every estimate a strategy computes is planning code and is timed by the episode's
:class:`~namo_cli.timing.PlanningClock`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from namo_cli.belief import Belief, KnownBox, Scan
from namo_cli.boxes_in_view import PathCost, path_with_boxes_s
from namo_cli.decision import (
    Decision,
    Detection,
    bypass_time_s,
    choose,
    drop_off_xy,
    removal_time_s,
)
from namo_cli.failures import Failure
from namo_cli.geometry.astar import GridPath
from namo_cli.geometry.pathmap import dilated_path
from namo_cli.removal.types import PULL_CLEARANCE_M
from namo_cli.stock.known_space import (
    KnownSpaceSearch,
    clear_space,
    excluding,
    exclusion_radius_m,
    search_like,
    unseen_parts,
)
from namo_cli.stock.proposers import StockProposal, StockProposer
from namo_cli.stock.pulled_open import PulledOpen
from namo_cli.stock.situation import StockSituation
from namo_cli.stock.way_open import WayOpenTest
from namo_cli.timing import PlanningClock

if TYPE_CHECKING:  # the cost network (torch) loads only when `ours` is built
    from namo_cli.cost.estimator import CostEstimator


@dataclass
class StrategyContext:
    """What strategies may use: the robot's map, the clock, the proposer, the speed.

    Attributes:
        belief: The robot's map, with the platform's decision clearance (what stock
            poses and detours are planned with).
        clock: The planning clock: everything a strategy computes is planning.
        proposer: The stock-region proposer.
        social_cost: ``(H, W)`` social cost of the static map.
        speed_mps: Cruise speed [m/s].
        robot_radius_m: Robot radius [m].
        planning_belief: The map the robot re-plans with (its own clearance); the rest of
            the way after a removal is planned on it. ``belief`` when None.
        traverse_s: The platform's time to follow a path [s] (the drive's dynamics for a
            differential drive); length / speed when None.
        plan_removal: Plans removing a box to a stock pose on the platform, from where
            the robot is (the plan, or why none exists); timed in ``clock``.
        known_space: When set, a detection whose visible space holds no accepted stock
            pose is proposed one in known free space out of view
            (:mod:`namo_cli.stock.known_space`); None: visible space only.
        excluded_stock: Stock centres [m] revisited away, by box name: no proposal
            comes within :func:`~namo_cli.stock.known_space.exclusion_radius_m` of them.
        scan: The detection's lidar scan: in known space out of view, the returns the
            map does not explain mark movables (used by ``known_space`` only).
        people_delay_s: Expected delay [s] of driving a distance [m] among the people
            seen so far (:func:`namo_cli.people.density.expected_delay_s`); None when no
            one walks.
        pulled_open: A stock pose in view is accepted only if its removal can be planned
            and the way stays open from where the pull ends
            (:class:`~namo_cli.stock.pulled_open.PulledOpen`; needs ``plan_removal``);
            False: the way-open test from the translated drop-off only.
        dead_end_window_px: At a dead end (no detour, no stock pose in the proposer's
            window) the stock searches run again in a window this wide [px]
            (:func:`propose_dead_end_stock`); 0: the episode's dead end stands.
    """

    belief: Belief
    clock: PlanningClock
    proposer: StockProposer
    social_cost: np.ndarray
    speed_mps: float
    robot_radius_m: float
    planning_belief: Belief | None = None
    traverse_s: Callable[..., float] | None = None
    plan_removal: Callable[[KnownBox, tuple[float, float]], Any] | None = None
    known_space: KnownSpaceSearch | None = None
    excluded_stock: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    scan: Scan | None = None
    people_delay_s: Callable[[float], float] | None = None
    pulled_open: bool = False
    dead_end_window_px: int = 0

    def time_along_s(self, path: GridPath | None, yaw_rad: float | None = None) -> float:
        """Time to follow ``path`` [s] from heading ``yaw_rad`` (the robot's own when
        None): the platform's model, else eq. (4)'s length / speed."""
        if path is None:
            return math.inf
        if self.traverse_s is None:
            return bypass_time_s(path, self.speed_mps)
        return self.traverse_s(path) if yaw_rad is None else self.traverse_s(path, yaw_rad)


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


def way_open_test(detection: Detection, ctx: StrategyContext) -> WayOpenTest:
    """Stock centre [m] -> with the box put down there, the planner (the belief's grid and
    clearance) still finds a path from the drop-off to the goal."""

    def drop_off(xy: tuple[float, float]) -> tuple[float, float]:
        return drop_off_xy(detection, StockProposal(xy[0], xy[1], 0.0, 0.0, 0), ctx.robot_radius_m)

    return WayOpenTest(ctx.belief, detection.box, detection.goal_xy_m, drop_off)


def propose_stock(
    detection: Detection, ctx: StrategyContext, flush_ok: bool = True
) -> StockProposal | None:
    """The configured proposer's stock pose for the detected box (timed): the best one that
    keeps the way open (:func:`way_open_test`), and with ``ctx.pulled_open`` whose removal
    can be planned and leaves the way open from where its pull ends (``flush_ok``: also
    by a flush pull, one that keeps no clearance from the walls).

    When it finds none and ``ctx.known_space`` is set, the best such pose in known free
    space out of view, marked ``unseen`` (:mod:`namo_cli.stock.known_space`). Poses
    revisited away (``ctx.excluded_stock``) are refused by both searches.
    """
    clock = ctx.clock
    with clock.measure("stock_proposal"):
        # The removal plans the tests make are charged once (task_plan, motion_plan), not
        # again as stock proposal.
        others_s = clock.total_s - clock.components["stock_proposal"]
        situation = stock_situation(detection, ctx)
        accept = way_open_test(detection, ctx)
        excluded = ctx.excluded_stock.get(detection.box.name, ())
        if excluded:
            accept = excluding(accept, excluded, exclusion_radius_m(detection.box.size_m))
        in_view = accept
        if ctx.pulled_open and ctx.plan_removal is not None:
            # The drop-off the way-open test assumes is 0.15-0.67 m from where the pull
            # really ends; a robot left in a pocket the box plugs needs the real end.
            in_view = PulledOpen(
                accept,
                ctx.plan_removal,
                ctx.belief,
                detection.box,
                detection.goal_xy_m,
                flush_ok=flush_ok,
            )
        stock = ctx.proposer.propose(situation, in_view)
        if stock is None and ctx.known_space is not None:
            stock = ctx.known_space.propose(
                situation,
                ctx.belief,
                detection.box,
                detection.goal_xy_m,
                accept,
                ctx.plan_removal,
                excluded,
                ctx.scan,
            )
        nested_s = clock.total_s - clock.components["stock_proposal"] - others_s
    if nested_s:
        clock.components["stock_proposal"] -= nested_s
    return stock


#: The decision's record of a stock pose the dead-end search found.
DEAD_END_PART = "stock_dead_end"


def propose_dead_end_stock(detection: Detection, ctx: StrategyContext) -> StockProposal | None:
    """The last resort of a dead end: no detour exists and no stock pose was accepted in
    the proposer's window, so the box must go farther (back along a corridor to the room
    the robot came from, say). The searches of :func:`propose_stock` run again, the
    brute-force search in a window of ``ctx.dead_end_window_px``, with the same tests
    (the way stays open from where the pull ends), the same score (distance + social
    weight x social cost) and the same acceptance budget; the RL policy, trained on its
    own reach, is not asked. The window's default, 320 px (8 m at 0.025 m/px), reaches
    poses up to 4 m from the box, as far as the pull planner's 6 m window, centred
    between box and pose, holds a pull. A pose
    reached by a pull that keeps its clearance from the walls goes first: the nearest
    pose is often in the corner of the room at the corridor's mouth, where a flush pull
    scrapes a wall and sticks (measured on the ``room_behind`` family).

    The episode asks it (:meth:`~namo_cli.episode.EpisodeRunner.apply`) only where it
    would otherwise end with ``no_detour_no_stock``: after a strategy found neither a
    detour nor a stock pose and no earlier bypass can be taken back. So it changes no
    episode that succeeded without it. The removal's decision records
    :data:`DEAD_END_PART` = 1 in its parts.

    Returns:
        The pose, or ``None`` when the wider window has none either (or the search is off).
    """
    window = ctx.dead_end_window_px
    if window <= 0:
        return None
    search = search_like(ctx.proposer, window)
    known = ctx.known_space
    if known is not None:
        known = replace(known, search=search)
    wide = replace(ctx, proposer=search, known_space=known)
    for flush_ok in (False, True):
        stock = propose_stock(detection, wide, flush_ok)
        if stock is not None:
            return stock
    return None


def stock_situation(detection: Detection, ctx: StrategyContext) -> StockSituation:
    """The stock-region situation of a detection (visibility, dilated path, box)."""
    spec = ctx.belief.spec
    return StockSituation(
        spec=spec,
        # The pull's clearance from walls and unseen space (clear_space).
        visible=clear_space(detection.visible, spec.resolution_m, PULL_CLEARANCE_M),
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
    may_remove: ClassVar[bool] = False

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        return bypass_decision(plan_detour(detection, ctx), ctx.speed_mps, "priority bypass")


@dataclass(frozen=True)
class RemovalStrategy:
    """Priority removal: always remove; detour when no stock region is found."""

    name: str = "removal"

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        stock = propose_stock(detection, ctx)
        if stock is not None:
            return Decision("remove", "priority removal", stock=stock, parts=unseen_parts(stock))
        return bypass_decision(
            plan_detour(detection, ctx),
            ctx.speed_mps,
            "no stock region found",
            Failure.NO_DETOUR_NO_STOCK,
        )


@dataclass(frozen=True)
class DetourFirstStrategy:
    """Detour first, remove only when no detour exists: namosim's agent (Stilman and
    Kuffner 2005 as Renault et al. implement it: plan with the movables as obstacles,
    move a box only when no path exists), a baseline beyond the paper's three."""

    name: str = "detour_first"

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        detour = plan_detour(detection, ctx)
        if detour is not None:
            return bypass_decision(detour, ctx.speed_mps, "a detour exists")
        stock = propose_stock(detection, ctx)
        if stock is not None:
            return Decision("remove", "no detour: removal", stock=stock, parts=unseen_parts(stock))
        return Decision(
            "fail",
            "neither a detour nor a stock region",
            bypass_time_s=math.inf,
            failure=Failure.NO_DETOUR_NO_STOCK,
        )


@dataclass(frozen=True)
class OursStrategy:
    """The paper's method (III-C): compare predicted total times, take the smaller.

    :func:`~namo_cli.decision.bypass_time_s` against
    :func:`~namo_cli.decision.removal_time_s` (infinite without a detour, or without a
    stock pose), :func:`~namo_cli.decision.choose` the smaller.

    Attributes:
        estimator: The removal-time estimator (the cost network).
        boxes_in_view: Charge both options' paths for the seen boxes they touch.
        rest_from: ``pull_end``: the rest of the way starts where the planned pull leaves
            the robot (when the removal was planned); ``translated``: at the grasp offset
            translated to the stock pose (:func:`~namo_cli.decision.drop_off_xy`).
    """

    estimator: CostEstimator
    name: str = "ours"
    boxes_in_view: bool = True
    rest_from: str = "pull_end"

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        detour = plan_detour(detection, ctx)
        bypass_s = ctx.time_along_s(detour)
        parts: dict[str, float] = {
            "detour_length_m": math.inf if detour is None else detour.length_m,
            "detour_time_s": bypass_s,
        }
        stock = propose_stock(detection, ctx)
        removal_s = math.inf
        each_s = math.inf  # one more removal's predicted time (boxes in view)
        plan = None
        if stock is not None:
            stock_xy = (stock.x_m, stock.y_m)
            if ctx.plan_removal is not None and self.estimator.needs_plan:
                # The removal is planned now: its lengths are the estimator's inputs, and
                # a removal that cannot be planned is not an option.
                plan = ctx.plan_removal(detection.box, stock_xy)
            with ctx.clock.measure("cost_estimation"):
                box = detection.box
                if isinstance(plan, str):
                    parts["removal_unplanned"] = 1.0
                else:
                    predicted = self.estimator.predict_s(
                        ctx.belief.static,
                        ctx.belief.spec,
                        detection.robot_xy_m,
                        box.pose,
                        box.size_m,
                        stock_xy,
                        plan=plan,
                        robot_yaw_rad=detection.robot_yaw_rad,
                    )
                    each_s = predicted
                    end = self._pull_end(plan)
                    yaw = None if end is None else end[2]

                    def rest_time_s(path: GridPath | None) -> float:
                        return ctx.time_along_s(path, yaw)

                    removal_s = removal_time_s(
                        predicted,
                        ctx.planning_belief or ctx.belief,
                        detection,
                        stock,
                        ctx.robot_radius_m,
                        ctx.speed_mps,
                        parts,
                        rest_time_s,
                        self._rest_cost(detection, ctx, predicted, parts, rest_time_s),
                        None if end is None else end[:2],
                    )
            if stock.unseen is not None:
                # The stated risk of an unseen movable on the pose (stock.known_space).
                parts.update(unseen_parts(stock))
                removal_s += stock.unseen.penalty_s
        if self.boxes_in_view and detour is not None:
            with ctx.clock.measure("detour"):
                cost = path_with_boxes_s(
                    ctx.belief, detour, detection.robot_xy_m, detection.goal_xy_m,
                    ctx.time_along_s, each_s, ctx.belief.avoid | {detection.box.name},
                )  # fmt: skip
            bypass_s = cost.time_s
            _in_view_parts(parts, "detour", cost)
        turn_parts(parts, ctx.speed_mps)
        if ctx.people_delay_s is not None:
            bypass_s, removal_s = people_parts(
                parts, ctx.people_delay_s, bypass_s, removal_s, detection, stock, plan
            )
        return choose(bypass_s, removal_s, detour, stock, parts, plan)

    def _pull_end(self, plan: Any) -> tuple[float, float, float] | None:
        """Where the robot will stand after unloading, ``(x [m], y [m], yaw [rad])``: the
        end of the planned pull (a differential drive that pulled backwards first turns
        to face the way on); None when the rest starts at the translated drop-off."""
        if self.rest_from != "pull_end" or plan is None or isinstance(plan, str):
            return None
        x, y, yaw = plan.pull.robot_poses[-1][:3]
        return (float(x), float(y), float(yaw))

    def _rest_cost(
        self,
        detection: Detection,
        ctx: StrategyContext,
        each_s: float,
        parts: dict[str, float],
        time_s: Callable[[GridPath | None], float],
    ) -> Callable[[Belief, GridPath, tuple[float, float]], float] | None:
        """The rest after the removal, timed by ``time_s`` with the boxes in view on it
        counted."""
        if not self.boxes_in_view:
            return None

        def rest_s(trial: Belief, path: GridPath, drop: tuple[float, float]) -> float:
            cost = path_with_boxes_s(
                trial, path, drop, detection.goal_xy_m, time_s, each_s,
                trial.avoid | {detection.box.name},
            )  # fmt: skip
            _in_view_parts(parts, "rest", cost)
            return cost.time_s

        return rest_s


def _in_view_parts(parts: dict[str, float], option: str, cost: PathCost) -> None:
    """Record what the boxes in view added to an option's path (decision records)."""
    if cost.boxes:
        parts[f"{option}_boxes_in_view"] = float(len(cost.boxes))
        parts[f"{option}_in_view_s"] = cost.time_s - cost.plain_s
        parts[f"{option}_in_view_around"] = float(cost.plan == "around")


def people_parts(
    parts: dict[str, float],
    delay_s: Callable[[float], float],
    bypass_s: float,
    removal_s: float,
    detection: Detection,
    stock: StockProposal | None,
    plan: Any,
) -> tuple[float, float]:
    """Both estimates with the expected delay among people added, the terms in ``parts``:
    the detour's length for bypass; the approach, the pull and the rest of the way for
    removal (planned lengths, or robot-box distance and stock move without a plan)."""
    detour_m = parts.get("detour_length_m", math.inf)
    parts["detour_people_s"] = delay_s(detour_m)
    if stock is not None and math.isfinite(removal_s):
        if plan is not None and not isinstance(plan, str):
            nav = np.asarray(plan.nav_xy, dtype=float)
            travel = float(np.hypot(*np.diff(nav, axis=0).T).sum()) if len(nav) > 1 else 0.0
            travel += float(plan.pull.length_m)
        else:
            bx, by, _ = detection.box.pose
            travel = math.hypot(bx - detection.robot_xy_m[0], by - detection.robot_xy_m[1])
            travel += math.hypot(stock.x_m - bx, stock.y_m - by)
        parts["removal_travel_m"] = travel
        parts["rest_people_s"] = delay_s(travel + parts.get("rest_length_m", 0.0))
        removal_s += parts["rest_people_s"]
    return bypass_s + parts["detour_people_s"], removal_s


def turn_parts(parts: dict[str, float], speed_mps: float) -> None:
    """Add the drive's share of the detour's and the rest's time [s]: what the
    platform's traverse time adds to length / speed (for the differential drive its turns
    in place, slowing into corners, accelerating and braking; 0 for the holonomic base).
    The names keep ``turn``: in place turns are most of it."""
    for name in ("detour", "rest"):
        length, time_s = parts.get(f"{name}_length_m"), parts.get(f"{name}_time_s")
        if length is not None and time_s is not None and math.isfinite(time_s):
            parts[f"{name}_turn_s"] = max(0.0, time_s - length / speed_mps)


def strategy_names() -> tuple[str, ...]:
    """Every strategy, by the name the CLI takes."""
    return ("bypass", "removal", "detour_first", "ours", "oracle")
