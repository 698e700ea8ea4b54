"""The robot's map, and the bypass / removal decisions on hand-built situations."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from namo_cli.belief import Belief, KnownBox, distance_to_box_m
from namo_cli.failures import Failure
from namo_cli.geometry.grid import GridSpec, rasterize_aabb
from namo_cli.stock.proposers import SamplingProposer, SearchProposer
from namo_cli.strategies import (
    BypassStrategy,
    Detection,
    DetourFirstStrategy,
    RemovalStrategy,
    StrategyContext,
    stock_situation,
)
from namo_cli.timing import PlanningClock

RES = 0.05


def corridor(closed_loop: bool) -> Belief:
    """A 1.4 m corridor (y 1-2.4) from x 0 to 6 with an alcove below x 2.6-3.4; a loop
    round the top when ``closed_loop``."""
    spec = GridSpec.covering(6.0, 5.0, RES)
    occ = rasterize_aabb(spec, 0, 0, 6, 1.0)
    occ &= ~rasterize_aabb(spec, 2.6, 0.4, 3.4, 1.0)  # the alcove
    occ |= rasterize_aabb(spec, 0, 2.4, 6, 5.0)
    if closed_loop:
        occ &= ~rasterize_aabb(spec, 0, 2.4, 1.2, 4.4)  # up at the west end,
        occ &= ~rasterize_aabb(spec, 0, 3.2, 6, 4.4)  # along the top,
        occ &= ~rasterize_aabb(spec, 4.8, 2.4, 6, 4.4)  # down at the east end
    return Belief(spec, occ, 0.25)


def detection(belief: Belief, box: KnownBox) -> Detection:
    belief.boxes[box.name] = box
    path = belief.plan((0.6, 1.7), (5.6, 1.7))
    assert path is not None
    visible = ~belief.obstacles()
    visible |= belief.box_mask(box.name)
    return Detection(box, (0.6, 1.7), (5.6, 1.7), path, visible)


def context(belief: Belief, proposer=None) -> StrategyContext:
    return StrategyContext(
        belief,
        PlanningClock(),
        proposer or SearchProposer(window_px=60),
        np.zeros(belief.spec.shape),
        0.5,
        0.25,
    )


BOX = KnownBox("box1", (3.0, 1.7, 0.0), (0.4, 0.4))


def test_distance_to_box() -> None:
    pts = np.array([[3.0, 1.7], [3.5, 1.7], [3.5, 2.2]])
    d = distance_to_box_m(pts, BOX)
    assert np.allclose(d, [0.0, 0.3, math.hypot(0.3, 0.3)])


def test_undecided_box_stays_out_of_the_plan_until_avoided() -> None:
    belief = corridor(closed_loop=False)
    belief.boxes["box1"] = BOX
    assert belief.plan((0.6, 1.7), (5.6, 1.7)) is not None  # box undecided: planned through
    path = belief.plan((0.6, 1.7), (5.6, 1.7))
    assert belief.path_blocked_by("box1", path.cells)
    belief.avoid.add("box1")
    assert belief.plan((0.6, 1.7), (5.6, 1.7)) is None  # a 1.2 m corridor, box in the middle


def test_bypass_fails_without_detour_and_detours_with_one() -> None:
    closed = corridor(closed_loop=False)
    decision = BypassStrategy().decide(detection(closed, BOX), context(closed))
    assert decision.action == "fail" and decision.bypass_time_s == math.inf
    loop = corridor(closed_loop=True)
    ctx = context(loop)
    decision = BypassStrategy().decide(detection(loop, BOX), ctx)
    assert decision.action == "bypass"
    assert decision.detour is not None and decision.detour.length_m > 5.0 * 1.3
    assert math.isclose(decision.bypass_time_s, decision.detour.length_m / 0.5)
    assert ctx.clock.components["detour"] > 0


def test_removal_proposes_a_valid_stock_pose_off_the_path() -> None:
    belief = corridor(closed_loop=True)
    det = detection(belief, BOX)
    ctx = context(belief)
    decision = RemovalStrategy().decide(det, ctx)
    assert decision.action == "remove" and decision.stock is not None
    situation = stock_situation(det, ctx)
    cell = belief.spec.world_to_cell(decision.stock.x_m, decision.stock.y_m)
    assert situation.is_valid(cell)
    assert decision.stock.move_m > 0.2
    assert decision.stock.y_m < 1.4  # in the alcove's side of the corridor
    assert ctx.clock.components["stock_proposal"] > 0


def test_removal_without_stock_region_detours() -> None:
    belief = corridor(closed_loop=True)
    det = detection(belief, BOX)
    blind = Detection(det.box, det.robot_xy_m, det.goal_xy_m, det.path, belief.box_mask("box1"))
    decision = RemovalStrategy().decide(blind, context(belief))
    assert decision.action == "bypass" and decision.reason == "no stock region found"


def test_detour_first_detours_when_it_can_and_removes_only_when_it_cannot() -> None:
    loop = corridor(closed_loop=True)
    decision = DetourFirstStrategy().decide(detection(loop, BOX), context(loop))
    assert decision.action == "bypass" and decision.detour is not None
    closed = corridor(closed_loop=False)
    det = detection(closed, BOX)
    decision = DetourFirstStrategy().decide(det, context(closed))
    assert decision.action == "remove" and decision.stock is not None
    blind = Detection(det.box, det.robot_xy_m, det.goal_xy_m, det.path, closed.box_mask("box1"))
    decision = DetourFirstStrategy().decide(blind, context(closed))
    assert decision.action == "fail" and decision.failure is Failure.NO_DETOUR_NO_STOCK


def test_search_is_the_closest_valid_pose_and_sampling_no_closer() -> None:
    belief = corridor(closed_loop=True)
    det = detection(belief, BOX)
    ctx = context(belief)
    situation = stock_situation(det, ctx)
    best = SearchProposer(window_px=60).propose(situation)
    rows, cols = situation.valid_centres(60)
    br, bc = situation.box_cell
    assert math.isclose(best.move_m, np.hypot(rows - br, cols - bc).min() * RES, abs_tol=RES)
    sampled = SamplingProposer(n_samples=200, window_px=60, seed=1).propose(situation)
    assert sampled is not None and sampled.move_m >= best.move_m - 1e-9
    assert situation.is_valid(belief.spec.world_to_cell(sampled.x_m, sampled.y_m))


def _ending_at(end: tuple[float, float], calls: list[tuple[float, float]]):
    """A removal planner whose every pull ends at ``end`` (it records the poses asked)."""
    from types import SimpleNamespace

    def plan_removal(box: KnownBox, xy: tuple[float, float]) -> object:
        calls.append(xy)
        return SimpleNamespace(pull=SimpleNamespace(robot_poses=np.array([[*end, 0.0]])))

    return plan_removal


def test_in_view_a_pose_whose_pull_ends_cut_off_is_refused() -> None:
    """With ``pulled_open`` a pose in view is tested from where its pull really ends: a
    pull that leaves the robot in the alcove behind the box it put down is refused, one
    that ends in the corridor is not, and without ``pulled_open`` the removal is never
    planned while proposing."""
    belief = corridor(closed_loop=False)
    det = detection(belief, BOX)
    calls: list[tuple[float, float]] = []
    open_end = replace(context(belief), plan_removal=_ending_at((2.0, 1.7), calls))
    open_end.pulled_open = True
    stock = RemovalStrategy().decide(det, open_end).stock
    assert stock is not None and calls == [(stock.x_m, stock.y_m)]
    calls.clear()
    pocket = replace(context(belief), plan_removal=_ending_at((3.0, 0.45), calls))
    pocket.pulled_open = True
    refused = RemovalStrategy().decide(det, pocket)
    assert calls and (stock.x_m, stock.y_m) in calls
    assert refused.stock is None or (refused.stock.x_m, refused.stock.y_m) != (
        stock.x_m,
        stock.y_m,
    )
    calls.clear()
    plain = replace(context(belief), plan_removal=_ending_at((3.0, 0.45), calls))
    assert RemovalStrategy().decide(det, plain).stock == stock and not calls
