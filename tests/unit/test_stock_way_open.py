"""Stock poses that keep the way open (issue 13): proposers under an acceptance test."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from scipy.ndimage import distance_transform_edt

from namo_cli.belief import Belief, KnownBox
from namo_cli.decision import Detection, drop_off_xy
from namo_cli.geometry.grid import GridSpec, rasterize_aabb
from namo_cli.geometry.pathmap import dilated_path
from namo_cli.params import Params
from namo_cli.removal.types import PULL_CLEARANCE_M
from namo_cli.scenes.families import family_scene
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.stock.proposers import SamplingProposer, SearchProposer, StockProposal
from namo_cli.stock.rl import PolicyInfo, RLProposer
from namo_cli.stock.situation import StockSituation
from namo_cli.stock.situations import demo_bank, seen_free_space
from namo_cli.stock.way_open import AcceptBudget, WayOpenTest, first_accepted

RES = 0.025
RADIUS, MARGIN = 0.25, 0.03
BOX = KnownBox("box1", (2.55, 2.85, 0.0), (0.45, 0.45))
ROBOT, GOAL = (1.0, 2.0), (4.2, 2.0)


# --------------------------------------------------------------------------- helpers


def doorway() -> Belief:
    """5 x 4 m, a wall at x 2.5-2.6 with a 0.9 m doorway (y 2.4-3.3), 0.1 m jambs on the
    west side; the planner's map (radius 0.25 m + clearance 0.03 m)."""
    spec = GridSpec.covering(5.0, 4.0, RES)
    occ = rasterize_aabb(spec, 2.5, 0.0, 2.6, 4.0)
    occ &= ~rasterize_aabb(spec, 2.5, 2.4, 2.6, 3.3)
    occ |= rasterize_aabb(spec, 2.4, 2.3, 2.5, 2.4) | rasterize_aabb(spec, 2.4, 3.3, 2.5, 3.4)
    return Belief(spec, occ, RADIUS, MARGIN)


def situation_of(
    belief: Belief, det: Detection, dilation_m: float, seen: np.ndarray
) -> StockSituation:
    """The stock situation as the strategies build it, the path dilated by ``dilation_m``."""
    spec = belief.spec
    clear = distance_transform_edt(seen) * RES > PULL_CLEARANCE_M
    return StockSituation(
        spec=spec,
        visible=seen & clear,
        path_dilated=dilated_path(spec, det.path.cells, dilation_m),
        box_pose=det.box.pose,
        box_size_m=det.box.size_m,
        social_cost=np.zeros(spec.shape),
        robot_xy_m=det.robot_xy_m,
    )


def doorway_case(box: KnownBox = BOX) -> tuple[Belief, Detection, np.ndarray]:
    """The box in the doorway, seen from 1.6 m; the room beyond the wall unseen."""
    belief = doorway()
    belief.boxes[box.name] = box
    path = belief.plan(ROBOT, GOAL)
    assert path is not None
    west = np.zeros(belief.spec.shape, dtype=bool)
    west[:, : int(2.5 / RES)] = True
    seen = (~belief.obstacles() & west) | belief.box_mask(box.name)
    return belief, Detection(box, ROBOT, GOAL, path, seen), seen


def way_open_test(belief: Belief, det: Detection, slack_m: float = 0.0) -> WayOpenTest:
    def drop(xy: tuple[float, float]) -> tuple[float, float]:
        return drop_off_xy(det, StockProposal(xy[0], xy[1], 0.0, 0.0, 0), RADIUS)

    return WayOpenTest(belief, det.box, det.goal_xy_m, drop, slack_m=slack_m)


def planner_path_length(belief: Belief, det: Detection, proposal: StockProposal) -> float:
    """The planner's own answer, as the removal estimate asks it: inf when no path."""
    box = det.box
    placed = KnownBox(box.name, (proposal.x_m, proposal.y_m, box.pose[2]), box.size_m)
    path = belief.with_box(placed).plan(drop_off_xy(det, proposal, RADIUS), det.goal_xy_m)
    return math.inf if path is None else path.length_m


class Counting:
    """An acceptance test that records its calls and answers with ``rule``."""

    def __init__(self, rule) -> None:
        self.rule = rule
        self.calls: list[tuple[float, float]] = []

    def __call__(self, xy: tuple[float, float]) -> bool:
        self.calls.append(xy)
        return bool(self.rule(xy))


class ConstantActor(torch.nn.Module):
    """An actor with constant logits (up, left, right, down): it always prefers the same
    moves, at no cost per step."""

    def __init__(self, logits: list[float]) -> None:
        super().__init__()
        self.logits = torch.tensor(logits)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.logits.expand(obs.shape[0], -1)


UP_FIRST = PolicyInfo("improved", False, "paper", 64, True, 2, 30, 80, 0, True)


def open_strip() -> StockSituation:
    """4 x 4 m all seen, the dilated path on rows 70..90, a 0.4 m box at (80, 80)."""
    spec = GridSpec((160, 160), RES)
    path = np.zeros(spec.shape, dtype=bool)
    path[70:91, :] = True
    return StockSituation(
        spec=spec,
        visible=np.ones(spec.shape, dtype=bool),
        path_dilated=path,
        box_pose=(*spec.cell_to_world(80, 80), 0.0),
        box_size_m=(0.4, 0.4),
        social_cost=np.zeros(spec.shape),
        robot_xy_m=spec.cell_to_world(80, 20),
    )


# --------------------------------------------------------------------------- no test: no change


@pytest.fixture(scope="module")
def bank_situations() -> list[StockSituation]:
    bank = demo_bank(8, seed=0)
    return [bank.situation(k) for k in range(len(bank))]


def test_without_a_test_every_proposer_returns_what_it_did(
    bank_situations: list[StockSituation],
) -> None:
    always = Counting(lambda xy: True)
    rl = RLProposer(ConstantActor([1.0, 0.5, 0.0, -1.0]), UP_FIRST)
    found = {"search": 0, "sampling": 0, "rl": 0}
    for sit in bank_situations:
        for weight in (0.0, 1.0):
            search = SearchProposer(120, weight)
            got = search.propose(sit)
            assert got == search.propose(sit, None)
            # The reference: the argmin of the score over every valid centre.
            rows, cols = sit.valid_centres(120)
            if rows.size == 0:
                assert got is None
                continue
            br, bc = sit.box_cell
            score = np.hypot(rows - br, cols - bc) * RES + weight * sit.social_cost[rows, cols]
            k = int(np.argmin(score))
            assert (got.x_m, got.y_m) == sit.spec.cell_to_world(int(rows[k]), int(cols[k]))
            assert got.checks == 0 and not got.fallback
            # A test that accepts everything is asked once and changes nothing else.
            tested = search.propose(sit, always)
            assert tested == replace(got, checks=1)
            found["search"] += 1
        a = SamplingProposer(40, seed=5).propose(sit)
        b = SamplingProposer(40, seed=5).propose(sit, always)
        assert (a is None) == (b is None)
        if a is not None:
            assert b == replace(a, checks=1)
            found["sampling"] += 1
        r0, r1 = rl.propose(sit), rl.propose(sit, always)
        assert (r0 is None) == (r1 is None)
        if r0 is not None:
            assert r1 == replace(r0, checks=1)
            found["rl"] += 1
    assert min(found.values()) >= 2  # each branch was exercised


# --------------------------------------------------------------------------- the doorway


def test_the_test_is_the_planner_bit_for_bit() -> None:
    belief, det, _ = doorway_case()
    # Another box already decided about, and the box's own stale entry in `avoid`.
    belief.boxes["other"] = KnownBox("other", (1.2, 3.4, 0.3), (0.4, 0.3))
    belief.avoid |= {"other", BOX.name}
    test = way_open_test(belief, det)
    outcomes = set()
    for x in np.arange(1.6, 2.35, 0.1):
        for y in np.arange(2.9, 3.7, 0.1):
            xy = (float(x), float(y))
            stock = StockProposal(xy[0], xy[1], 0.0, 0.0, 0)
            want = planner_path_length(belief, det, stock)
            got = test.plan(xy)
            assert (got is None) == math.isinf(want)
            if got is not None:
                assert got.length_m == want
            outcomes.add(got is None)
            assert test(xy) == (got is not None)
    assert outcomes == {True, False}  # some poses close the way, some do not
    assert len(test.paths) > 0


def test_a_bare_radius_pose_against_the_jamb_is_refused_for_one_that_leaves_a_path() -> None:
    belief, det, seen = doorway_case()
    # The situation banks (and the training of the RL policy) dilate the path by the
    # bare radius: the closest pose then leaves 0.5 m where the planner needs 0.56 m.
    sit = situation_of(belief, det, RADIUS, seen)
    search = SearchProposer(120, 0.0)
    best = search.propose(sit)
    assert best is not None and best.x_m < 2.4 and best.y_m > 2.9  # at the jamb, robot side
    assert math.isinf(planner_path_length(belief, det, best))
    accept = Counting(way_open_test(belief, det))
    got = search.propose(sit, accept)
    assert got is not None and (got.x_m, got.y_m) != (best.x_m, best.y_m)
    assert math.isfinite(planner_path_length(belief, det, got))
    assert sit.is_valid(sit.spec.world_to_cell(got.x_m, got.y_m))
    assert got.checks == len(accept.calls) <= AcceptBudget().max_checks
    assert got.move_m >= best.move_m  # the price: a little farther


def test_at_the_planner_clearance_the_test_still_holds() -> None:
    # A 0.45 m box at yaw 0 has its edges on cell centres: the proposer's envelope kernel
    # and the planner's footprint may differ there by a row of cells; whatever the
    # kernel says, the pose returned under the test leaves the planner a path.
    belief, det, seen = doorway_case()
    sit = situation_of(belief, det, RADIUS + MARGIN, seen)
    got = SearchProposer(120, 0.0).propose(sit, way_open_test(belief, det))
    assert got is not None and 1 <= got.checks <= AcceptBudget().max_checks
    assert math.isfinite(planner_path_length(belief, det, got))


def test_a_pose_that_keeps_the_way_open_is_accepted_at_once() -> None:
    belief, det, seen = doorway_case(KnownBox("box1", BOX.pose, (0.44, 0.44)))
    sit = situation_of(belief, det, RADIUS + MARGIN, seen)
    plain = SearchProposer(120, 0.0).propose(sit)
    assert math.isfinite(planner_path_length(belief, det, plain))
    got = SearchProposer(120, 0.0).propose(sit, way_open_test(belief, det))
    assert got == replace(plain, checks=1)


def test_slack_refuses_a_pose_that_leaves_only_the_bare_minimum() -> None:
    belief, det, seen = doorway_case()
    sit = situation_of(belief, det, RADIUS + MARGIN, seen)
    plain = SearchProposer(120, 0.0).propose(sit)
    slack = way_open_test(belief, det, slack_m=0.05)
    assert not slack((plain.x_m, plain.y_m))
    got = SearchProposer(120, 0.0).propose(sit, slack)
    assert got is not None and got.checks > 1 and got.move_m > plain.move_m


def test_a_generated_doorway_layout() -> None:
    # doorways_037: a box in a 0.9 m doorway with jambs, seen from 2 m along the path.
    params = Params()
    scene = family_scene("doorways", 37)
    grid = rasterize_scene(scene, RES)
    belief = Belief(grid.spec, grid.static, RADIUS, MARGIN)
    (b,) = scene.boxes
    box = KnownBox(b.name, (b.x_m, b.y_m, b.yaw_rad), (b.size_x_m, b.size_y_m))
    start, goal = scene.start_region.center, scene.goal_region.center
    path = belief.plan(start, goal)
    xy = grid.spec.cells_to_world(path.cells)
    d = np.hypot(xy[:, 0] - b.x_m, xy[:, 1] - b.y_m)
    far = np.flatnonzero(d[: int(np.argmin(d))] >= 2.0)
    k = int(far[-1]) if far.size else 0  # 2 m before the box, or the start when nearer
    robot = (float(xy[k, 0]), float(xy[k, 1]))
    belief.boxes[box.name] = box
    seen = seen_free_space(grid.static, belief.box_mask(box.name), grid.spec, robot, params)
    det = Detection(box, robot, goal, belief.plan(robot, goal), seen)
    sit = situation_of(belief, det, RADIUS, seen)
    best = SearchProposer(120, 0.0).propose(sit)
    assert math.isinf(planner_path_length(belief, det, best))
    got = SearchProposer(120, 0.0).propose(sit, way_open_test(belief, det))
    assert got is not None and math.isfinite(planner_path_length(belief, det, got))


# --------------------------------------------------------------------------- the budget


def test_the_test_is_called_at_most_k_times_on_spread_out_poses() -> None:
    sit = open_strip()
    budget = AcceptBudget(max_checks=5, spread_m=0.1)
    for proposer in (SearchProposer(120, 0.0, budget), SamplingProposer(400, accept_budget=budget)):
        never = Counting(lambda xy: False)
        assert proposer.propose(sit, never) is None
        assert len(never.calls) == 5
        pts = np.array(never.calls)
        gaps = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
        assert gaps[~np.eye(5, dtype=bool)].min() > 0.1
    # The first pose asked about is the one returned without a test.
    first = Counting(lambda xy: False)
    SearchProposer(120, 0.0, budget).propose(sit, first)
    plain = SearchProposer(120, 0.0).propose(sit)
    assert first.calls[0] == (plain.x_m, plain.y_m)


def test_first_accepted_returns_the_best_accepted_candidate() -> None:
    spec = GridSpec((10, 40), RES)
    cols = np.arange(40)
    rows = np.zeros(40, dtype=int)
    scores = np.abs(cols - 5).astype(float)  # best at column 5, then 4 and 6, ...
    beyond = Counting(lambda xy: xy[0] > spec.cell_to_world(0, 20)[0])
    k, checks = first_accepted(spec, rows, cols, scores, beyond, AcceptBudget(12, 0.1))
    # Asked: 5, 0, 10, 15, 20 (each kills the columns within 4 px = 0.1 m), then 25; 21
    # is never asked, it lies within 0.1 m of the rejected 20.
    asked = [spec.world_to_cell(*xy)[1] for xy in beyond.calls]
    assert asked == [5, 0, 10, 15, 20, 25] and k == 25 and checks == 6
    # Without the spread, every column is asked in score order: 21 is found, 22 checks in.
    exact = Counting(beyond.rule)
    k, checks = first_accepted(spec, rows, cols, scores, exact, AcceptBudget(40, 0.0))
    assert k == 21 and checks == 22
    assert first_accepted(spec, rows, cols, scores, exact, AcceptBudget(16, 0.0)) == (None, 16)


def test_rl_falls_back_to_the_search_when_its_pose_closes_the_way() -> None:
    sit = open_strip()
    box_y = sit.box_pose[1]
    rl = RLProposer(ConstantActor([1.0, 0.5, 0.0, -1.0]), UP_FIRST)  # goes up
    own = rl.propose(sit)
    assert own is not None and own.y_m > box_y and not own.fallback
    below = Counting(lambda xy: xy[1] < box_y)
    got = rl.propose(sit, below)
    assert got is not None and got.fallback and got.y_m < box_y
    assert got.steps == own.steps and got.checks == len(below.calls) <= 12
    search = SearchProposer(accept_budget=AcceptBudget(11))
    assert (got.x_m, got.y_m) == (lambda s: (s.x_m, s.y_m))(search.propose(sit, below))
    never = Counting(lambda xy: False)
    assert rl.propose(sit, never) is None and len(never.calls) == 12


def test_the_windowed_start_snap_is_the_planners() -> None:
    from namo_cli.scenes.raster import nearest_free_cell
    from namo_cli.stock.way_open import _nearest_free

    rng = np.random.default_rng(0)
    spec = GridSpec((60, 80), RES)
    for density in (0.02, 0.3, 0.9):
        free = rng.random(spec.shape) < density
        for _ in range(30):
            xy = (float(rng.uniform(-0.3, 2.3)), float(rng.uniform(-0.3, 1.8)))
            assert _nearest_free(free, spec, xy, 6) == nearest_free_cell(free, spec, *xy)
    assert _nearest_free(np.zeros(spec.shape, dtype=bool), spec, (1.0, 1.0), 6) is None
