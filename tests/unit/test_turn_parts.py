"""The decision records the turn time of each option beside its length and time."""

from __future__ import annotations

import math

import pytest

from namo_cli.strategies import turn_parts


def test_turn_time_is_what_the_traverse_adds_to_length_over_speed() -> None:
    parts = {"detour_length_m": 10.0, "detour_time_s": 23.5, "rest_length_m": 4.0}
    parts["rest_time_s"] = 8.0
    turn_parts(parts, 0.5)
    assert parts["detour_turn_s"] == pytest.approx(3.5)
    assert parts["rest_turn_s"] == pytest.approx(0.0)


def test_no_turn_part_without_a_finite_option() -> None:
    parts = {"detour_length_m": math.inf, "detour_time_s": math.inf}
    turn_parts(parts, 0.5)
    assert "detour_turn_s" not in parts and "rest_turn_s" not in parts


def test_the_context_passes_the_start_heading_to_the_platform() -> None:
    import numpy as np

    from namo_cli.geometry.astar import GridPath
    from namo_cli.strategies import StrategyContext

    seen: list[float | None] = []

    def traverse_s(path: GridPath, yaw_rad: float | None = None) -> float:
        seen.append(yaw_rad)
        return 1.0

    ctx = StrategyContext(None, None, None, None, 0.5, 0.25, traverse_s=traverse_s)  # type: ignore[arg-type]
    path = GridPath(np.zeros((2, 2), dtype=np.int64), 1.0)
    ctx.time_along_s(path)
    ctx.time_along_s(path, 2.5)
    assert seen == [None, 2.5]
    assert StrategyContext(None, None, None, None, 0.5, 0.25).time_along_s(path) == 2.0  # type: ignore[arg-type]
