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
