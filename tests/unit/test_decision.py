"""The decision of III-C on hand-built costs, infinite ones included."""

from __future__ import annotations

import math

import numpy as np
import pytest

from namo_cli.geometry.astar import GridPath
from namo_cli.stock.proposers import StockProposal
from namo_cli.strategies import choose

DETOUR = GridPath(np.zeros((2, 2), dtype=np.int64), 10.0)
STOCK = StockProposal(1.0, 1.0, 0.5, 0.2, 3)


@pytest.mark.parametrize(
    ("bypass_s", "removal_s", "action"),
    [
        (20.0, 12.0, "remove"),
        (12.0, 20.0, "bypass"),
        (15.0, 15.0, "bypass"),  # a tie: no interaction needed
        (math.inf, 30.0, "remove"),  # no detour: removal whatever it costs
        (30.0, math.inf, "bypass"),  # no stock region
        (math.inf, math.inf, "fail"),
    ],
)
def test_choose(bypass_s: float, removal_s: float, action: str) -> None:
    detour = None if math.isinf(bypass_s) else DETOUR
    stock = None if math.isinf(removal_s) else STOCK
    decision = choose(bypass_s, removal_s, detour, stock)
    assert decision.action == action
    assert decision.bypass_time_s == bypass_s and decision.removal_time_s == removal_s
    if action == "remove":
        assert decision.stock is STOCK
    if action == "bypass":
        assert decision.detour is DETOUR


def test_the_rest_of_the_way_starts_where_the_planned_pull_ends() -> None:
    """Eq. (5)'s rest: from the given drop-off (the planned pull's end) when there is one,
    else from the grasp offset translated to the stock pose."""
    from namo_cli.belief import Belief, KnownBox
    from namo_cli.decision import Detection, drop_off_xy, removal_time_s
    from namo_cli.geometry.grid import GridSpec

    spec = GridSpec.covering(6.0, 3.0, 0.025)
    belief = Belief(spec, np.zeros(spec.shape, dtype=bool), 0.25, 0.03)
    box = KnownBox("box1", (3.0, 1.5, 0.0), (0.4, 0.4))
    belief.boxes[box.name] = box
    robot, goal = (1.0, 1.5), (5.5, 1.5)
    path = belief.plan(robot, goal)
    assert path is not None
    det = Detection(box, robot, goal, path, np.ones(spec.shape, dtype=bool))
    stock = StockProposal(3.0, 2.5, 1.0, 0.0, 0)
    translated: dict[str, float] = {}
    removal_time_s(2.0, belief, det, stock, 0.25, 0.5, translated)
    assert (translated["drop_off_x_m"], translated["drop_off_y_m"]) == pytest.approx(
        drop_off_xy(det, stock, 0.25)
    )
    pulled: dict[str, float] = {}
    total = removal_time_s(2.0, belief, det, stock, 0.25, 0.5, pulled, drop_xy_m=(4.5, 1.5))
    assert (pulled["drop_off_x_m"], pulled["drop_off_y_m"]) == (4.5, 1.5)
    assert pulled["rest_length_m"] == pytest.approx(1.0, abs=0.05)
    assert total == pytest.approx(2.0 + pulled["rest_length_m"] / 0.5)
    assert translated["rest_length_m"] > pulled["rest_length_m"] + 1.0
