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


def test_the_rest_after_a_planned_removal_starts_where_its_pull_ends() -> None:
    """With the plan, eq. (5)'s rest is planned from the pull's last robot pose (with the
    box where the pull leaves it), not from the translated grasp."""
    from types import SimpleNamespace

    from namo_cli.belief import Belief, KnownBox
    from namo_cli.decision import Detection, removal_time_s
    from namo_cli.geometry.grid import GridSpec

    spec = GridSpec((80, 200), 0.05, 0.0, 0.0)  # 10 m x 4 m, open
    static = np.zeros(spec.shape, dtype=bool)
    belief = Belief(spec, static, 0.25)
    box = KnownBox("b", (5.0, 2.0, 0.0), (0.4, 0.4))
    path = belief.plan((1.0, 2.0), (9.0, 2.0))
    detection = Detection(box, (3.0, 2.0), (9.0, 2.0), path, np.ones(spec.shape, bool))
    stock = StockProposal(5.0, 3.2, 1.2, 0.0, 0)
    plan = SimpleNamespace(
        pull=SimpleNamespace(
            robot_poses=np.array([[4.5, 2.0, 0.0], [8.0, 3.2, 0.0]]),
            box_poses=np.array([[5.0, 2.0, 0.0], [5.0, 3.2, 0.0]]),
        )
    )
    without, with_plan = {}, {}
    removal_time_s(0.0, belief, detection, stock, 0.25, 0.5, without)
    removal_time_s(0.0, belief, detection, stock, 0.25, 0.5, with_plan, None, plan)
    assert with_plan["rest_length_m"] == pytest.approx(math.hypot(1.0, 1.2), abs=0.1)
    assert without["rest_length_m"] > with_plan["rest_length_m"] + 2.0
