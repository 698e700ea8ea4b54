"""Stock poses with the box turned a quarter (issue 13): a fallback for a non-square box
that enters an alcove only sideways; every own-yaw pose is planned as before."""

from __future__ import annotations

import copy
import math
import pickle
from dataclasses import replace

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.geometry.grid import GridSpec, rasterize_aabb
from namo_cli.params import load_params
from namo_cli.planning.motion import plan_pull
from namo_cli.planning.turned_pull import (
    TURN_KEY_M,
    TurnedCoord,
    goal_headings,
    stock_yaw_of,
    turned_xy,
)
from namo_cli.removal.holonomic import plan_box_removal
from namo_cli.stock.known_space import KnownSpaceSearch, StockWatch
from namo_cli.stock.proposers import SearchProposer
from namo_cli.strategies import Detection, RemovalStrategy, StrategyContext, propose_stock
from namo_cli.timing import PlanningClock

RES = 0.05
GOAL = (5.6, 1.45)
ROBOT = (0.6, 1.45)
PARAMS = load_params(None)


def corridor_alcove(alcove_w_m: float = 1.0) -> Belief:
    """A 0.9 m corridor (y 1.0-1.9) from x 0 to 6, an alcove 0.95 m deep from x 3.3."""
    spec = GridSpec.covering(6.0, 2.4, RES)
    occ = np.ones(spec.shape, dtype=bool)
    occ &= ~rasterize_aabb(spec, 0.0, 1.0, 6.0, 1.9)
    occ &= ~rasterize_aabb(spec, 3.3, 0.0, 3.3 + alcove_w_m, 1.0)
    occ |= rasterize_aabb(spec, 0.0, 0.0, 6.0, 0.05)
    return Belief(spec, occ, PARAMS.robot.radius_m)


def situation(box: KnownBox, alcove_w_m: float = 1.0) -> tuple[Belief, Detection, StrategyContext]:
    """The box detected from the west, the corridor seen up to x = 3 (the alcove unseen),
    and a context whose removals are planned by the simple tier's planner."""
    belief = corridor_alcove(alcove_w_m)
    belief.boxes[box.name] = box
    path = belief.plan(ROBOT, GOAL)
    assert path is not None
    visible = ~belief.obstacles() & rasterize_aabb(belief.spec, 0.0, 0.0, 3.0, 2.4)
    visible |= belief.box_mask(box.name)
    det = Detection(box, ROBOT, GOAL, path, visible)
    clock = PlanningClock()

    def plan_removal(b: KnownBox, xy: tuple[float, float]) -> object:
        return plan_box_removal(belief, belief.boxes[b.name], ROBOT, 0.0, xy, PARAMS, clock)

    ctx = StrategyContext(
        belief,
        clock,
        SearchProposer(window_px=60),
        np.zeros(belief.spec.shape),
        0.5,
        PARAMS.robot.radius_m,
        plan_removal=plan_removal,
        known_space=KnownSpaceSearch(SearchProposer(window_px=60)),
    )
    return belief, det, ctx


def test_goal_headings_keep_the_footprint_unless_a_yaw_is_asked() -> None:
    assert goal_headings(16, False, 0.3) == [0, 8]
    assert goal_headings(16, True, 0.3) == [0, 4, 8, 12]
    # A quarter turn: +90 or -90 degrees (the same footprint for a rectangle).
    assert goal_headings(16, False, 0.3, 0.3 + math.pi / 2) == [4, 12]
    assert goal_headings(16, False, 0.3, 0.3 - math.pi / 2) == [4, 12]
    assert goal_headings(16, True, 0.3, 0.3 + math.pi / 2) == [0, 4, 8, 12]


def test_a_turned_pose_carries_its_yaw_and_a_plain_one_nothing() -> None:
    x, y = turned_xy((3.8, 0.5), 1.2)
    assert isinstance(x, TurnedCoord) and math.isclose(x, 3.8 + TURN_KEY_M)
    assert float(x) != 3.8  # never the own-yaw pose's key
    assert stock_yaw_of((x, y)) == 1.2 and stock_yaw_of((3.8, 0.5)) is None
    for again in (copy.deepcopy(x), pickle.loads(pickle.dumps(x))):
        assert stock_yaw_of((again, y)) == 1.2 and again == x
    assert stock_yaw_of(tuple([x, y])) == 1.2  # the episode rebuilds the tuple


def test_a_stock_yaw_turns_the_pull_onto_it() -> None:
    spec = GridSpec.covering(4.0, 4.0, RES)
    occ = np.zeros(spec.shape, dtype=bool)
    box = (2.0, 2.0, 0.0)
    grasp = (2.0 - 0.24 - 0.25 - PARAMS.sim.grasp_standoff_m, 2.0)
    args = (occ, spec, grasp, 0.0, box, (0.48, 0.36), (2.0, 2.8), 0.25)
    own = plan_pull(*args)
    turned = plan_pull(*args, stock_yaw_rad=math.pi / 2)
    assert own is not None and turned is not None
    assert math.isclose(math.cos(own.box_poses[-1, 2]) ** 2, 1.0, abs_tol=1e-9)
    assert math.isclose(math.sin(turned.box_poses[-1, 2]) ** 2, 1.0, abs_tol=1e-9)
    assert np.allclose(turned.box_poses[-1, :2], (2.0, 2.8))


def test_a_non_square_box_goes_into_the_alcove_turned() -> None:
    box = KnownBox("box1", (2.6, 1.45, 0.0), (0.48, 0.36))
    belief, det, ctx = situation(box)
    stock = propose_stock(det, ctx)
    assert stock is not None and stock.unseen is not None
    assert stock.yaw_rad is not None and math.isclose(abs(stock.yaw_rad), math.pi / 2)
    assert 3.3 < stock.x_m < 4.3 and stock.y_m < 1.0  # in the alcove
    xy = (stock.x_m, stock.y_m)  # as the episode hands it to the platform
    assert stock_yaw_of(xy) == stock.yaw_rad
    plan = ctx.plan_removal(box, xy)  # type: ignore[misc]
    assert not isinstance(plan, str)
    assert math.isclose(math.sin(plan.pull.box_poses[-1, 2]) ** 2, 1.0, abs_tol=1e-9)
    # The watch covers the turned footprint: it sees a box standing across it.
    watch = StockWatch(belief, box, xy)
    belief.boxes["other"] = KnownBox("other", (stock.x_m, stock.y_m + 0.2, 0.0), (0.1, 0.1))
    assert watch.taken_by() == "other"
    # The same pose without the turn cannot be planned: the box fits only sideways.
    assert isinstance(ctx.plan_removal(box, (float(stock.x_m) - TURN_KEY_M, xy[1])), str)  # type: ignore[misc]
    assert RemovalStrategy().decide(det, ctx).action == "remove"


def test_a_pose_with_the_own_footprint_is_found_as_before() -> None:
    # A wider alcove takes the box at its own yaw: no turn, not even tried.
    box = KnownBox("box1", (2.6, 1.45, 0.0), (0.48, 0.36))
    _, det, ctx = situation(box, alcove_w_m=1.6)
    stock = propose_stock(det, ctx)
    assert stock is not None and stock.yaw_rad is None
    assert stock_yaw_of((stock.x_m, stock.y_m)) is None
    assert type(stock.x_m) is float


def test_a_square_box_is_never_turned() -> None:
    box = KnownBox("box1", (2.6, 1.45, 0.0), (0.4, 0.4))
    _, det, ctx = situation(box, alcove_w_m=0.7)  # too small for a 0.4 m box + robot
    asked: list[object] = []
    plan = ctx.plan_removal

    def spy(b: KnownBox, xy: tuple[float, float]) -> object:
        asked.append(stock_yaw_of(xy))
        return plan(b, xy)  # type: ignore[misc]

    ctx.plan_removal = spy
    stock = propose_stock(det, ctx)
    assert asked and set(asked) == {None}  # every footprint of a square box is its own
    assert stock is None or stock.yaw_rad is None


def test_the_planned_removal_records_the_pull_clearance() -> None:
    box = KnownBox("box1", (2.6, 1.45, 0.0), (0.48, 0.36))
    wide = corridor_alcove(alcove_w_m=1.6)
    wide.boxes[box.name] = box
    plan = plan_box_removal(wide, box, ROBOT, 0.0, (4.1, 0.45), PARAMS, PlanningClock())
    assert not isinstance(plan, str) and plan.pull_clearance_m == 0.03


def test_a_turned_pull_with_clearance_goes_before_a_flush_one() -> None:
    box = KnownBox("box1", (2.6, 1.45, 0.0), (0.48, 0.36))
    _, det, ctx = situation(box, alcove_w_m=1.6)
    plan = ctx.plan_removal

    def flush_unless_turned(b: KnownBox, xy: tuple[float, float]) -> object:
        p = plan(b, xy)  # type: ignore[misc]
        if isinstance(p, str) or stock_yaw_of(xy) is not None:
            return p
        return replace(p, pull_clearance_m=0.0)  # as if only a flush pull reached it

    ctx.plan_removal = flush_unless_turned
    stock = propose_stock(det, ctx)
    assert stock is not None and stock.yaw_rad is not None
    # Without a clearance pull either way, the flush own-yaw pose, as before.
    ctx.plan_removal = lambda b, xy: (
        "no_pull_path" if stock_yaw_of(xy) is not None else flush_unless_turned(b, xy)
    )
    again = propose_stock(det, ctx)
    assert again is not None and again.yaw_rad is None


def test_without_the_clearance_preference_a_flush_own_pose_goes_first() -> None:
    box = KnownBox("box1", (2.6, 1.45, 0.0), (0.48, 0.36))
    _, det, ctx = situation(box, alcove_w_m=1.6)
    plan = ctx.plan_removal

    def flush_unless_turned(b: KnownBox, xy: tuple[float, float]) -> object:
        p = plan(b, xy)  # type: ignore[misc]
        turned = stock_yaw_of(xy) is not None
        return p if isinstance(p, str) or turned else replace(p, pull_clearance_m=0.0)

    ctx.plan_removal = flush_unless_turned
    ctx.known_space = KnownSpaceSearch(SearchProposer(window_px=60), prefer_clearance=False)
    stock = propose_stock(det, ctx)
    assert stock is not None and stock.yaw_rad is None
