"""A dead end with nothing to take back: the box must go farther than the proposer looks.

The ``room_behind`` family: a 0.85-0.95 m corridor blocked by a box 1.6-3.0 m in, no
detour, no room for the box within the proposer's window; the only stock space is the
room the robot came from. Every strategy that may remove a box used to end there with
``no_detour_no_stock``; the episode now searches again in ``stock.dead_end_window_px``
(:func:`namo_cli.strategies.propose_dead_end_stock`) and pulls the box back into the room.
Development layouts (seed 9), not the family's benchmark set (seed 0).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from namo_cli.episode import EpisodeRecord, run_episode
from namo_cli.oracle import OracleStrategy
from namo_cli.params import Params, load_params
from namo_cli.scenes.registry import resolve_scene
from namo_cli.stock import make_proposer
from namo_cli.strategies import DEAD_END_PART, DetourFirstStrategy, OursStrategy, RemovalStrategy

LAYOUTS = ("room_behind_s9_000", "room_behind_s9_001")


class _ConstantEstimate:
    """A removal-time estimator stand-in: at a dead end the estimate decides nothing."""

    needs_plan = False

    def predict_s(self, *args: object, **kwargs: object) -> float:
        return 10.0


def episode(layout: str, strategy: object, params: Params | None = None) -> EpisodeRecord:
    params = params or load_params(None)
    proposer = make_proposer(params, Path("unused"))
    return run_episode(resolve_scene(layout), strategy, 0, params, proposer)


def without_dead_end_search() -> Params:
    params = load_params(None)
    return dataclasses.replace(
        params, stock=dataclasses.replace(params.stock, dead_end_window_px=0)
    )


@pytest.mark.parametrize("layout", LAYOUTS)
def test_without_the_search_the_dead_end_ends_the_episode(layout: str) -> None:
    rec = episode(layout, RemovalStrategy(), without_dead_end_search())
    assert not rec.success and rec.failure_reason == "no_detour_no_stock"
    assert [d["action"] for d in rec.decisions] == ["fail"]


@pytest.mark.parametrize(
    "strategy",
    [RemovalStrategy(), DetourFirstStrategy(), OursStrategy(_ConstantEstimate()), OracleStrategy()],  # type: ignore[arg-type]
    ids=["removal", "detour_first", "ours", "oracle"],
)
def test_the_box_goes_back_into_the_room_behind(strategy: object) -> None:
    layout = LAYOUTS[0]
    scene = resolve_scene(layout)
    rec = episode(layout, strategy)
    assert rec.success, (rec.failure_reason, rec.failure_detail)
    fail, remove = rec.decisions
    assert fail["action"] == "fail" and fail["fallback"] == "dead end: a stock pose farther away"
    assert remove["action"] == "remove" and remove["estimate_parts"][DEAD_END_PART] == 1.0
    # Farther than the proposer's window reaches (half of 120 px at 0.025 m/px), and out
    # of the corridor: in the start room, behind the corridor's mouth.
    box = scene.boxes[0]
    sx, sy = remove["stock_xy_m"]
    assert math.hypot(sx - box.x_m, sy - box.y_m) > 1.5
    fx, fy, _ = rec.boxes_final[box.name]
    mouth_to_box = scene.properties["box_from_start_m"]
    start = np.array(scene.start_region.center)
    assert np.hypot(fx - box.x_m, fy - box.y_m) > mouth_to_box - 0.5
    assert np.hypot(fx - start[0], fy - start[1]) < np.hypot(box.x_m - start[0], box.y_m - start[1])
    assert np.hypot(*(np.array(rec.trajectory_xy_m[-1]) - rec.goal_xy_m)) < 0.3


def test_the_second_layout_too_by_priority_removal() -> None:
    rec = episode(LAYOUTS[1], RemovalStrategy())
    assert rec.success, (rec.failure_reason, rec.failure_detail)
    assert rec.decisions[-1]["estimate_parts"][DEAD_END_PART] == 1.0
