"""Boxes in view count: an option's path is charged the boxes in view it would touch."""

from __future__ import annotations

import math

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.boxes_in_view import boxes_on_path, path_with_boxes_s
from namo_cli.geometry.grid import GridSpec, rasterize_aabb

RES = 0.05
START, GOAL = (0.6, 1.7), (5.6, 1.7)
AT_HAND = KnownBox("box1", (3.0, 1.7, 0.0), (0.4, 0.4))


def loop_corridor() -> Belief:
    """A 1.4 m corridor (y 1-2.4) from x 0 to 6 and a loop over the top (y 3.2-4.4)."""
    spec = GridSpec.covering(6.0, 5.0, RES)
    occ = rasterize_aabb(spec, 0, 0, 6, 1.0) | rasterize_aabb(spec, 0, 2.4, 6, 5.0)
    occ &= ~rasterize_aabb(spec, 0, 2.4, 1.2, 4.4)
    occ &= ~rasterize_aabb(spec, 0, 3.2, 6, 4.4)
    occ &= ~rasterize_aabb(spec, 4.8, 2.4, 6, 4.4)
    belief = Belief(spec, occ, 0.25)
    belief.boxes[AT_HAND.name] = AT_HAND
    return belief


def detour(belief: Belief):
    path = belief.plan(START, GOAL, boxes=belief.avoid | {AT_HAND.name})
    assert path is not None
    return path


def time_s(path) -> float:
    return path.length_m / 0.5


def test_a_path_clear_of_boxes_in_view_costs_its_own_time() -> None:
    belief = loop_corridor()
    path = detour(belief)
    cost = path_with_boxes_s(belief, path, START, GOAL, time_s, 8.0, {AT_HAND.name})
    assert cost.plan == "plain" and cost.time_s == time_s(path) and cost.boxes == ()


def test_a_box_closing_the_detour_costs_one_more_removal() -> None:
    belief = loop_corridor()
    belief.boxes["box2"] = KnownBox("box2", (3.0, 3.8, 0.0), (0.4, 0.4))  # mid-loop
    path = detour(belief)
    assert boxes_on_path(belief, path, {AT_HAND.name}) == ["box2"]
    cost = path_with_boxes_s(belief, path, START, GOAL, time_s, 8.0, {AT_HAND.name})
    assert cost.plan == "through" and cost.boxes == ("box2",)
    assert math.isclose(cost.time_s, time_s(path) + 8.0)
    # Without a removal estimate no complete plan can be costed: the path's own time.
    blind = path_with_boxes_s(belief, path, START, GOAL, time_s, math.inf, {AT_HAND.name})
    assert blind.plan == "plain" and blind.time_s == time_s(path)


def test_a_box_the_detour_can_pass_costs_the_way_round_it() -> None:
    belief = loop_corridor()
    # A small box against the loop's inner wall: on the shortest way round, passable above.
    belief.boxes["box2"] = KnownBox("box2", (3.0, 3.35, 0.0), (0.2, 0.2))
    path = detour(belief)
    assert boxes_on_path(belief, path, {AT_HAND.name}) == ["box2"]
    cost = path_with_boxes_s(belief, path, START, GOAL, time_s, 8.0, {AT_HAND.name})
    assert cost.plan == "around"
    assert time_s(path) < cost.time_s < time_s(path) + 8.0
    around = belief.plan(START, GOAL, boxes={AT_HAND.name, "box2"})
    assert around is not None and not belief.path_blocked_by("box2", around.cells)
    assert math.isclose(cost.time_s, time_s(around))


def test_decided_boxes_and_the_box_at_hand_are_never_counted() -> None:
    belief = loop_corridor()
    belief.boxes["box2"] = KnownBox("box2", (3.0, 3.8, 0.0), (0.4, 0.4))
    straight = belief.plan(START, GOAL, boxes=set())
    assert straight is not None and belief.path_blocked_by(AT_HAND.name, straight.cells)
    assert boxes_on_path(belief, straight, {AT_HAND.name}) == []
    on_loop = belief.plan(START, GOAL, boxes={AT_HAND.name})
    assert on_loop is not None and boxes_on_path(belief, on_loop, {AT_HAND.name}) == ["box2"]
    belief.avoid.add("box2")  # decided about (bypassed, or stored): an obstacle, not a cost
    assert boxes_on_path(belief, on_loop, {AT_HAND.name}) == []
    assert np.isfinite(time_s(straight))
