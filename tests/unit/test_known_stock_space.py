"""Known free space as stock space (issue 13): the fallback, its cost, what it refuses."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np
from scipy.ndimage import distance_transform_edt

import namo_cli.strategies as strategies
from namo_cli.belief import Belief, KnownBox
from namo_cli.geometry.grid import GridSpec, rasterize_aabb, rasterize_rectangle
from namo_cli.params import load_params
from namo_cli.removal.types import PULL_CLEARANCE_M
from namo_cli.stock.known_space import (
    UNMAPPED_REACH_M,
    KnownSpaceSearch,
    PulledOpen,
    StockWatch,
    clear_space,
    exclusion_radius_m,
    unexplained,
    unmapped_space,
)
from namo_cli.stock.proposers import SearchProposer
from namo_cli.stock.way_open import WayOpenTest
from namo_cli.strategies import (
    Detection,
    OursStrategy,
    RemovalStrategy,
    StrategyContext,
    propose_dead_end_stock,
    propose_stock,
    stock_situation,
)
from namo_cli.timing import PlanningClock

RES = 0.05
BOX = KnownBox("box1", (2.6, 1.45, 0.0), (0.4, 0.4))
GOAL = (5.6, 1.45)
ROBOT = (0.6, 1.45)


def corridor_alcove() -> Belief:
    """A 0.9 m corridor (y 1.0-1.9) from x 0 to 6, an alcove 1 x 1 m below x 3.3-4.3."""
    spec = GridSpec.covering(6.0, 2.4, RES)
    occ = np.ones(spec.shape, dtype=bool)
    occ &= ~rasterize_aabb(spec, 0.0, 1.0, 6.0, 1.9)
    occ &= ~rasterize_aabb(spec, 3.3, 0.0, 4.3, 1.0)
    occ |= rasterize_aabb(spec, 0.0, 0.0, 6.0, 0.05)  # keep a wall under the alcove
    return Belief(spec, occ, 0.25)


def detection(belief: Belief, seen_up_to_x: float = 3.0) -> Detection:
    """The box detected from the west; the corridor is seen up to ``seen_up_to_x`` only."""
    belief.boxes[BOX.name] = BOX
    path = belief.plan(ROBOT, GOAL)
    assert path is not None
    visible = ~belief.obstacles()
    visible &= rasterize_aabb(belief.spec, 0.0, 0.0, seen_up_to_x, 2.4)
    visible |= belief.box_mask(BOX.name)
    return Detection(BOX, ROBOT, GOAL, path, visible)


def context(belief: Belief, **kwargs: object) -> StrategyContext:
    return StrategyContext(
        belief,
        PlanningClock(),
        SearchProposer(window_px=60),
        np.zeros(belief.spec.shape),
        0.5,
        0.25,
        **kwargs,  # type: ignore[arg-type]
    )


def inner_envelope(belief: Belief, xy: tuple[float, float]) -> np.ndarray:
    """The box's footprint at ``xy``, a cell smaller each side (the proposer's kernel
    rasterises on its own grid, a boundary cell apart)."""
    inner = (BOX.size_m[0] - 2 * RES, BOX.size_m[1] - 2 * RES)
    return rasterize_rectangle(belief.spec, xy, inner, 0.0)


def known(**kwargs: object) -> KnownSpaceSearch:
    return KnownSpaceSearch(SearchProposer(window_px=60), **kwargs)  # type: ignore[arg-type]


@dataclass
class FakeScan:
    origin_xy: tuple[float, float]
    angles_rad: np.ndarray
    ranges_m: np.ndarray
    max_range_m: float = 5.0


def ray_to(origin: tuple[float, float], point: tuple[float, float]) -> FakeScan:
    """A one-ray scan whose ray ends at ``point``."""
    dx, dy = point[0] - origin[0], point[1] - origin[1]
    return FakeScan(origin, np.array([math.atan2(dy, dx)]), np.array([math.hypot(dx, dy)]))


def test_defaults_match_the_stock_params() -> None:
    st = load_params(None).stock
    search = KnownSpaceSearch()
    assert st.known_space is True
    assert (st.unseen_occupied_p, st.unseen_revisit_s) == (search.occupied_p, search.revisit_s)
    assert search.clearance_m == PULL_CLEARANCE_M  # the removal layer's, one layer up


def test_no_visible_pose_falls_back_to_the_alcove_out_of_view() -> None:
    belief = corridor_alcove()
    det = detection(belief)
    assert RemovalStrategy().decide(det, context(belief)).action == "fail"  # as before
    ctx = context(belief, known_space=known())
    decision = RemovalStrategy().decide(det, ctx)
    assert decision.action == "remove" and decision.stock is not None
    stock, unseen = decision.stock, decision.stock.unseen
    assert unseen is not None and 0.0 < unseen.share <= 1.0
    assert math.isclose(unseen.penalty_s, 0.2 * unseen.share * 10.0)
    assert 3.3 < stock.x_m < 4.3 and stock.y_m < 1.2  # in the alcove, past the box
    assert decision.parts["stock_unseen"] == 1.0
    assert decision.parts["stock_unseen_penalty_s"] == unseen.penalty_s
    # The pull's clearance from the walls, off the path, and the way stays open.
    envelope = inner_envelope(belief, (stock.x_m, stock.y_m))
    free = ~belief.obstacles(belief.all_except(BOX.name))
    assert (envelope <= clear_space(free, RES, PULL_CLEARANCE_M)).all()
    assert not (envelope & stock_situation(det, ctx).path_dilated).any()
    placed = KnownBox(BOX.name, (stock.x_m, stock.y_m, 0.0), BOX.size_m)
    assert belief.with_box(placed).plan((stock.x_m - 0.55, 1.45), GOAL) is not None


def test_a_visible_pose_is_used_exactly_as_before() -> None:
    class Refuse(KnownSpaceSearch):
        def propose(self, *args: object, **kwargs: object) -> None:  # type: ignore[override]
            raise AssertionError("the fallback ran although a visible pose exists")

    belief = corridor_alcove()
    det = detection(belief, seen_up_to_x=6.0)  # the alcove in view
    before = propose_stock(det, context(belief))
    after = propose_stock(det, context(belief, known_space=Refuse()))
    assert before is not None and before == after and after.unseen is None
    assert RemovalStrategy().decide(det, context(belief, known_space=Refuse())).parts == {}


def test_known_boxes_and_unmapped_returns_are_not_stock_space() -> None:
    belief = corridor_alcove()
    det = detection(belief)
    first = propose_stock(det, context(belief, known_space=known()))
    assert first is not None
    # A box the robot knows where that pose was: the pose moves off it.
    other = KnownBox("box2", (first.x_m, first.y_m, 0.0), (0.3, 0.3))
    belief.boxes["box2"] = other
    moved = propose_stock(det, context(belief, known_space=known()))
    assert moved is not None
    env = inner_envelope(belief, (moved.x_m, moved.y_m))
    assert not (env & belief.box_mask("box2")).any()
    del belief.boxes["box2"]
    # A lidar return there, which the map does not explain: the same.
    scan = ray_to((2.0, 1.6), (first.x_m, first.y_m))
    blocked = unmapped_space(scan, belief)
    assert blocked[belief.spec.world_to_cell(first.x_m, first.y_m)]
    away = propose_stock(det, context(belief, known_space=known(), scan=scan))
    assert away is not None
    assert math.hypot(away.x_m - first.x_m, away.y_m - first.y_m) > UNMAPPED_REACH_M - RES
    # A return on a wall is explained by the map: nothing blocked.
    assert not unmapped_space(ray_to((2.0, 1.6), (2.0, 1.9)), belief).any()


def test_a_person_is_not_an_unmapped_return() -> None:
    from namo_cli.sim.lidar import PERSON_HIT, LidarScan

    belief = corridor_alcove()
    det = detection(belief)
    first = propose_stock(det, context(belief, known_space=known()))
    assert first is not None
    ray = ray_to((2.0, 1.6), (first.x_m, first.y_m))
    as_box = LidarScan(ray.origin_xy, ray.angles_rad, ray.ranges_m, np.array([7]), 5.0)
    as_person = replace(as_box, hit_body=np.array([PERSON_HIT]))
    assert unmapped_space(as_box, belief).any()
    assert not unmapped_space(as_person, belief).any()  # people walk on: not stock-blocking


def test_a_return_off_a_known_box_by_its_pose_noise_is_that_box() -> None:
    belief = corridor_alcove()
    belief.boxes[BOX.name] = BOX
    x, y, _ = BOX.pose
    east_face = x + BOX.size_m[0] / 2
    free = unexplained(belief)
    # The estimate 7 cm off the real face (2-3 sigma of the realistic box-pose noise):
    # explained by the box; 20 cm off, with nothing mapped there: something else.
    assert not free[belief.spec.world_to_cell(east_face + 0.07, y)]
    assert free[belief.spec.world_to_cell(east_face + 0.2, y)]


def test_a_revisited_pose_is_not_proposed_again() -> None:
    belief = corridor_alcove()
    det = detection(belief)
    first = propose_stock(det, context(belief, known_space=known()))
    assert first is not None
    ctx = context(belief, known_space=known(), excluded_stock={"box1": ((first.x_m, first.y_m),)})
    second = propose_stock(det, ctx)
    assert second is not None and second.unseen is not None
    assert math.hypot(second.x_m - first.x_m, second.y_m - first.y_m) > exclusion_radius_m(
        BOX.size_m
    )


def test_an_unplannable_removal_is_no_stock_pose() -> None:
    belief = corridor_alcove()
    det = detection(belief)
    ctx = context(belief, known_space=known(), plan_removal=lambda box, xy: "no_pull_path")
    assert propose_stock(det, ctx) is None
    assert RemovalStrategy().decide(det, ctx).action == "fail"


def test_pulled_open_tests_from_where_the_pull_really_ends() -> None:
    # A 0.6 m pocket below the corridor: a 0.5 m box at its mouth seals it.
    spec = GridSpec.covering(6.0, 2.4, RES)
    occ = np.ones(spec.shape, dtype=bool)
    occ &= ~rasterize_aabb(spec, 0.0, 1.0, 6.0, 1.9)
    occ &= ~rasterize_aabb(spec, 3.0, 0.0, 3.6, 1.0)
    occ |= rasterize_aabb(spec, 0.0, 0.0, 6.0, 0.05)
    belief = Belief(spec, occ, 0.25)
    box = KnownBox("box1", (1.5, 1.45, 0.0), (0.5, 0.5))
    belief.boxes[box.name] = box
    mouth = (3.3, 1.0)

    def ending_at(end: tuple[float, float]) -> PulledOpen:
        plan = SimpleNamespace(pull=SimpleNamespace(robot_poses=np.array([[*end, 0.0]])))
        return PulledOpen(lambda xy: True, lambda b, xy: plan, belief, box, GOAL)

    assert ending_at((2.5, 1.45))(mouth)  # in the corridor: the way is open
    assert not ending_at((3.3, 0.35))(mouth)  # in the pocket, behind the box it put down


def test_ours_adds_the_stated_risk_to_its_removal_estimate() -> None:
    class Stub:
        needs_plan = False

        def predict_s(self, *args: object, **kwargs: object) -> float:
            return 5.0

    ours = OursStrategy(Stub())  # type: ignore[arg-type]
    belief = corridor_alcove()
    det = detection(belief)
    decision = ours.decide(det, context(belief, known_space=known()))
    parts = decision.parts
    assert decision.action == "remove" and decision.stock is not None
    assert parts["stock_unseen"] == 1.0 and parts["stock_unseen_penalty_s"] > 0
    expected = 5.0 + parts["rest_time_s"] + parts["stock_unseen_penalty_s"]
    assert math.isclose(decision.removal_time_s, expected)
    free = ours.decide(det, context(belief, known_space=known(occupied_p=0.0)))
    assert math.isclose(free.removal_time_s, 5.0 + free.parts["rest_time_s"])


def test_stock_watch_sees_a_box_or_an_unmapped_return_on_the_way() -> None:
    belief = corridor_alcove()
    belief.boxes[BOX.name] = BOX
    stock = (3.8, 0.6)
    sweep = np.array([[2.6 + 0.1 * k, 1.45, 0.0] for k in range(10)])
    watch = StockWatch(belief, BOX, stock, sweep)
    assert watch.taken_by() is None
    assert watch.taken_by(ray_to((2.0, 1.6), (2.0, 1.9))) is None  # a wall
    assert watch.taken_by(ray_to((2.0, 1.2), (2.4, 1.45))) is None  # the box itself
    assert watch.taken_by(ray_to((2.0, 1.2), (3.8, 0.6))) == "an unmapped lidar return"
    assert watch.taken_by(ray_to((2.0, 1.2), (3.2, 1.45))) == "an unmapped lidar return"
    belief.boxes["box2"] = KnownBox("box2", (3.9, 0.4, 0.0), (0.3, 0.3))
    assert watch.taken_by() == "box2"


def test_clear_space_is_the_visible_stock_rule() -> None:
    belief = corridor_alcove()
    det = detection(belief)
    old = det.visible & (distance_transform_edt(det.visible) * RES > PULL_CLEARANCE_M)
    assert np.array_equal(stock_situation(det, context(belief)).visible, old)
    assert np.array_equal(clear_space(det.visible, RES, PULL_CLEARANCE_M), old)


def test_the_penalty_is_probability_times_share_times_revisit_cost() -> None:
    search = known(occupied_p=0.5, revisit_s=8.0)
    assert math.isclose(search.penalty_s(0.25), 1.0)
    assert replace(search, occupied_p=0.0).penalty_s(1.0) == 0.0


def test_pulled_open_refuses_a_pose_that_leaves_only_the_long_way_when_a_little_off() -> None:
    """A 0.9 m corridor with a loop round the top: a box against the lower wall leaves a
    gap just wide enough for the planner. The way exists with the box a few cm off, but
    with one cell more clearance from it only round the loop (3x longer), so the pose is
    refused; a lower box, which leaves room to spare, is accepted."""
    res = 0.025
    spec = GridSpec.covering(6.0, 3.8, res)
    occ = np.ones(spec.shape, dtype=bool)
    occ &= ~rasterize_aabb(spec, 0.0, 1.0, 6.0, 1.9)  # the corridor
    occ &= ~rasterize_aabb(spec, 0.0, 2.6, 6.0, 3.5)  # the loop's top corridor
    occ &= ~rasterize_aabb(spec, 0.0, 1.9, 0.9, 2.6)  # joined at the west end
    occ &= ~rasterize_aabb(spec, 5.1, 1.9, 6.0, 2.6)  # and at the east end
    belief = Belief(spec, occ, 0.25)
    clearance = belief.robot_radius_m + belief.margin_m
    end, goal = (2.0, 1.45), (5.6, 1.45)
    plan = SimpleNamespace(pull=SimpleNamespace(robot_poses=np.array([[*end, 0.0]])))

    def test_with_box_height(h: float) -> tuple[bool, float | None]:
        box = KnownBox("box1", (3.5, 1.0 + h / 2, 0.0), (0.4, h))
        belief.boxes = {box.name: box}
        accept = PulledOpen(lambda xy: True, lambda b, xy: plan, belief, box, goal)
        wider = WayOpenTest(belief, box, goal, lambda xy: end, slack_m=res).plan(box.pose[:2])
        return accept(box.pose[:2]), None if wider is None else wider.length_m

    # The gap above the box: 2 x clearance + 1 cm; one cell more clearance closes it.
    tight, wider_m = test_with_box_height(0.9 - 2 * clearance - 0.01)
    assert wider_m is not None and wider_m > 2.0 * (goal[0] - end[0])  # round the loop
    assert not tight
    roomy, _ = test_with_box_height(0.2)
    assert roomy


def corridor_room_beyond_reach() -> Belief:
    """The corridor of :func:`corridor_alcove` without its alcove, and a room below it at
    x 4.6-5.6: 2-3 m from the box, out of a 60 px (3 m) window's reach."""
    spec = GridSpec.covering(6.0, 2.4, RES)
    occ = np.ones(spec.shape, dtype=bool)
    occ &= ~rasterize_aabb(spec, 0.0, 1.0, 6.0, 1.9)
    occ &= ~rasterize_aabb(spec, 4.6, 0.1, 5.6, 1.0)
    return Belief(spec, occ, 0.25)


def test_a_dead_end_search_looks_farther_only_when_asked(monkeypatch) -> None:
    belief = corridor_room_beyond_reach()
    det = detection(belief, seen_up_to_x=6.0)
    assert propose_stock(det, context(belief, known_space=known())) is None  # out of reach
    off = context(belief, known_space=known(), dead_end_window_px=0)
    assert propose_dead_end_stock(det, off) is None
    calls: list[tuple[int, bool]] = []
    real = strategies.propose_stock

    def spy(detection: Detection, ctx: StrategyContext, flush_ok: bool = True):
        calls.append((ctx.proposer.window_px, flush_ok))  # type: ignore[attr-defined]
        assert ctx.known_space is None or ctx.known_space.search.window_px == 120
        return real(detection, ctx, flush_ok)

    monkeypatch.setattr(strategies, "propose_stock", spy)
    wide = context(belief, known_space=known(), dead_end_window_px=120)
    stock = propose_dead_end_stock(det, wide)
    assert stock is not None and 4.6 <= stock.x_m <= 5.6 and stock.y_m < 1.0
    assert calls == [(120, False)]  # a clearance pull first; found at once here
    calls.clear()
    nothing = corridor_alcove()  # its alcove taken: nowhere within 3 m either
    nothing.static[rasterize_aabb(nothing.spec, 3.3, 0.0, 4.3, 1.0)] = True
    det = detection(nothing, seen_up_to_x=6.0)
    assert propose_dead_end_stock(det, context(nothing, dead_end_window_px=120)) is None
    assert calls == [(120, False), (120, True)]
