"""Issue 13: the 0.9 m corridor whose only stock space is an alcove beyond the box, out of
view at the detection; the removal there, and the revisits when the alcove proves taken
or unreachable."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from namo_cli.episode import EpisodeRecord, run_episode
from namo_cli.oracle import OracleStrategy
from namo_cli.params import load_params
from namo_cli.platforms.simple import SimplePlatform
from namo_cli.scenes.registry import resolve_scene
from namo_cli.scenes.scene import MovableBox, Scene
from namo_cli.stock import make_proposer
from namo_cli.strategies import DEAD_END_PART, RemovalStrategy

#: A development layout of the family (another seed than the benchmark set's).
LAYOUT = "corridor_alcove_s9_000"


def episode(scene: Scene, strategy: object = None) -> EpisodeRecord:
    params = load_params(None)
    proposer = make_proposer(params, Path("unused"))
    return run_episode(scene, strategy or RemovalStrategy(), 0, params, proposer)


def with_box_in_alcove(scene: Scene, u: float, v: float) -> Scene:
    """The layout with a second box in its alcove, at ``(u, v)`` of the alcove's rect."""
    x0, y0, x1, y1 = scene.properties["alcove"]
    intruder = MovableBox("intruder", x0 + u * (x1 - x0), y0 + v * (y1 - y0), 0.35, 0.35)
    return dataclasses.replace(scene, boxes=[*scene.boxes, intruder])


@pytest.mark.parametrize(
    "strategy", [RemovalStrategy(), OracleStrategy()], ids=["removal", "oracle"]
)
def test_the_box_goes_to_the_alcove_out_of_view(strategy: object) -> None:
    scene = resolve_scene(LAYOUT)
    rec = episode(scene, strategy)
    assert rec.success, (rec.failure_reason, rec.failure_detail)
    (decision,) = rec.decisions
    assert decision["action"] == "remove" and decision["stock_unseen"]["share"] > 0.5
    x0, y0, x1, y1 = scene.properties["alcove"]
    fx, fy, _ = rec.boxes_final["box1"]
    # The box rests (at least half) in the alcove, the robot went past it to the goal.
    assert x0 - 0.1 < fx < x1 + 0.1 and y0 - 0.1 < fy < y1 + 0.1
    assert np.hypot(*(np.array(rec.trajectory_xy_m[-1]) - rec.goal_xy_m)) < 0.3


def test_a_box_seen_in_the_alcove_makes_the_robot_decide_again() -> None:
    scene = with_box_in_alcove(resolve_scene(LAYOUT), 0.75, 0.8)
    rec = episode(scene)
    first = rec.decisions[0]
    assert first["action"] == "remove" and "stock_unseen" in first
    assert first["revisit"].startswith("stock pose taken")
    assert len(rec.decisions) >= 2 and rec.decisions[1]["box"] == "box1"
    assert rec.failure_reason != "removal_failed"  # decided again, not failed
    # Nothing was pulled into the taken alcove: with no other room in reach, the
    # dead-end search moves the box farther (to an end room).
    x0, y0, x1, y1 = scene.properties["alcove"]
    for removal in rec.removals:
        fx, fy, _ = removal["box_final"]
        assert not (x0 - 0.1 < fx < x1 + 0.1 and y0 - 0.1 < fy < y1 + 0.1)
    assert rec.success and rec.decisions[-1]["estimate_parts"][DEAD_END_PART] == 1.0


def test_an_unreachable_alcove_makes_the_robot_decide_again(monkeypatch) -> None:
    real = SimplePlatform.plan_removal
    calls: list[int] = []

    def once_then_unreachable(self, *args, **kwargs):  # the proposal's plan, then none
        calls.append(1)
        return real(self, *args, **kwargs) if len(calls) == 1 else "no_pull_path"

    monkeypatch.setattr(SimplePlatform, "plan_removal", once_then_unreachable)
    rec = episode(resolve_scene(LAYOUT))
    assert rec.decisions[0]["revisit"] == "stock pose unreachable: no_pull_path"
    assert rec.decisions[-1]["action"] == "fail"  # no plan anywhere now: no stock pose
    assert rec.failure_reason == "no_detour_no_stock"


#: A development layout whose box is not square: it enters the alcove only turned a quarter.
NON_SQUARE = "corridor_alcove_s9_001"


def test_a_non_square_box_goes_into_the_alcove_turned_a_quarter() -> None:
    scene = resolve_scene(NON_SQUARE)
    (box,) = scene.boxes
    assert abs(box.size_x_m - box.size_y_m) > 0.05  # the pull may not turn it freely
    rec = episode(scene)
    assert rec.success, (rec.failure_reason, rec.failure_detail)
    assert rec.decisions[0]["action"] == "remove" and "stock_unseen" in rec.decisions[0]
    x0, y0, x1, y1 = scene.properties["alcove"]
    fx, fy, fyaw = rec.boxes_final["box1"]
    assert x0 - 0.1 < fx < x1 + 0.1 and y0 - 0.1 < fy < y1 + 0.1
    # Turned by about a quarter (either way) from where it stood.
    assert abs(math.sin(fyaw - box.yaw_rad)) > 0.9
