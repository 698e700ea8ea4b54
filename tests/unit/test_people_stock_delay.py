"""The delay a box's resting pose imposes on pedestrians (stock_delay). Pure 2D, tiny walks."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from namo_cli.errors import ParamsError, SceneError
from namo_cli.people.crowd import CrowdConfig
from namo_cli.people.stock_delay import (
    CONDITIONS,
    StockDelayConfig,
    episode_stock_delays,
    stock_pose_delay,
    summarise_stock_delay,
)
from namo_cli.scenes.scene import MovableBox, Rect, Scene

# The box starts in the corridor (x 1.8); where the robot sets it down is the question.
MIDDLE = (4.8, 1.5, 0.0)  # the middle of the 1.2 m corridor: 0.4 m left either side
SIDE_ROOM = (3.2, 3.4, 0.0)  # the back of the side room off the corridor
FAR = (8.6, 3.4, 0.0)  # the far corner of the end room, off every route


def _corridor() -> Scene:
    """9 x 3.8 m: a 1.2 m corridor (y 0.9-2.1, x 0.1-6.0), a 1.2 x 1.6 m side room off its
    north side (x 2.6-3.8), and a 2.8 x 3.6 m room at its east end."""
    static = (
        Rect(0.0, 0.0, 6.0, 0.9),
        Rect(0.0, 2.1, 2.6, 3.8),
        Rect(3.8, 2.1, 6.0, 3.8),
        Rect(2.6, 3.7, 3.8, 3.8),
        Rect(0.0, 0.9, 0.1, 2.1),
        Rect(6.0, 0.0, 9.0, 0.1),
        Rect(6.0, 3.7, 9.0, 3.8),
        Rect(8.9, 0.1, 9.0, 3.7),
        Rect(6.0, 0.1, 6.1, 0.9),
        Rect(6.0, 2.1, 6.1, 3.7),
    )
    return Scene(
        "corridor", "custom", 9.0, 3.8, Rect(0.2, 1.0, 0.6, 2.0), Rect(8.0, 1.0, 8.6, 2.0),
        static, (MovableBox("box", 1.8, 1.5, 0.4, 0.4),),
    )  # fmt: skip


def _ring() -> Scene:
    """6 x 4 m: 1.3 m corridors round a block; the box stands in the west one."""
    return Scene(
        "ring", "custom", 6.0, 4.0, Rect(0.2, 0.2, 0.8, 0.8), Rect(5.2, 3.2, 5.8, 3.8),
        (Rect(1.3, 1.3, 4.7, 2.7),), (MovableBox("box", 0.6, 3.3, 0.4, 0.4),),
    )  # fmt: skip


def _config(count: int = 4, duration_s: float = 60.0, seeds: int = 2) -> StockDelayConfig:
    return StockDelayConfig(
        duration_s=duration_s, warmup_s=5.0, seeds=seeds, crowd=CrowdConfig(count=count)
    )


def _stock_rows(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r["condition"] == "box_at_stock"]


def test_a_box_left_in_the_corridor_delays_people_more_than_one_in_the_side_room() -> None:
    scene, config = _corridor(), _config()
    middle = stock_pose_delay(scene, "box", MIDDLE, config, seed=0)
    side = stock_pose_delay(scene, "box", SIDE_ROOM, config, seed=0)
    assert [r["condition"] for r in middle] == list(CONDITIONS) * 2
    assert all(r["skipped"] == "" and r["n_people"] == 4 for r in middle + side)
    # The corridor is shut: people walk up to the box and turn back (give up).
    assert all(r["box_mode"] == "discs" for r in _stock_rows(middle))
    assert sum(r["trips_not_arrived"] for r in _stock_rows(middle)) > 0
    assert all(r["box_mode"] == "grid" for r in _stock_rows(side))
    m, s = summarise_stock_delay(middle), summarise_stock_delay(side)
    assert m["delay_vs_no_box_s"] > 15.0  # measured 23.4 s per person in 60 s
    assert abs(s["delay_vs_no_box_s"]) < 3.0  # measured 1.3 s
    assert m["delay_vs_no_box_s"] > s["delay_vs_no_box_s"] + 15.0
    # Moving the box out of the corridor (its origin at x 1.8 shuts it too) pays off.
    assert s["delay_vs_origin_s"] < -10.0


def test_a_box_off_every_route_costs_nothing_on_paired_seeds() -> None:
    rows = stock_pose_delay(_corridor(), "box", FAR, _config(), seed=0)
    by = {(r["seed"], r["condition"]): r for r in rows}
    for seed in (0, 1):
        stock, none = by[(seed, "box_at_stock")], by[(seed, "no_box")]
        # Within a millisecond: the box still shifts the clearance map a little, and a
        # line-of-sight test that grazes it may pass one 0.05 s sub-step later.
        assert stock["mean_delay_s"] == pytest.approx(none["mean_delay_s"], abs=1e-3)
        assert stock["trips"] == none["trips"]
        assert abs(stock["delay_vs_no_box_s"]) < 1e-3
        # Not equal by construction: the box at its origin (in the corridor) costs time.
        assert by[(seed, "box_at_origin")]["delay_vs_no_box_s"] > 5.0
    # And the seed matters: two seeds give different people.
    assert by[(0, "no_box")]["mean_delay_s"] != by[(1, "no_box")]["mean_delay_s"]


def test_same_seed_same_rows() -> None:
    scene, config = _corridor(), _config(seeds=1)
    a = stock_pose_delay(scene, "box", MIDDLE, config, seed=3)
    b = stock_pose_delay(scene, "box", MIDDLE, config, seed=3)
    assert len(a) == 3
    assert pd.DataFrame(a).equals(pd.DataFrame(b))
    c = stock_pose_delay(scene, "box", MIDDLE, config, seed=4)
    assert not pd.DataFrame(a).drop(columns="seed").equals(pd.DataFrame(c).drop(columns="seed"))


def test_a_detour_round_the_box_counts_as_delay() -> None:
    # One person alone: a box in the west corridor of a ring makes it walk round the block.
    rows = stock_pose_delay(_ring(), "box", (3.0, 0.65, 0.0), _config(count=1, seeds=1), seed=0)
    origin = next(r for r in rows if r["condition"] == "box_at_origin")
    assert origin["box_mode"] == "grid"  # the ring stays connected: people route round it
    assert origin["detour_s"] > 2.0  # measured 6.7 s
    # Without the detour charge the crowd's own delay would hardly differ (0.4 s).
    assert origin["delay_vs_no_box_s"] > 2.0
    assert origin["delay_vs_no_box_s"] - origin["detour_s"] < 1.0


def test_episode_rows_per_moved_box_and_skips() -> None:
    tiny = Scene(
        "tiny", "custom", 1.0, 1.0, Rect(0.1, 0.1, 0.3, 0.3), Rect(0.7, 0.7, 0.9, 0.9),
        (), (MovableBox("box", 0.5, 0.5, 0.2, 0.2),),
    )  # fmt: skip
    scenes = {"corridor": _corridor(), "tiny": tiny}
    initial = {"corridor": {"box": [1.8, 1.5, 0.0]}, "tiny": {"box": [0.5, 0.5, 0.0]}}

    def episode(scene: str, strategy: str, final: list[float]) -> dict:
        return {
            "scene": scene, "strategy": strategy, "seed": 7,
            "boxes_initial_json": json.dumps(initial[scene]),
            "boxes_final_json": json.dumps({"box": final}),
        }  # fmt: skip

    episodes = pd.DataFrame(
        [
            episode("corridor", "ours", list(SIDE_ROOM)),
            episode("corridor", "bypass", [1.83, 1.5, 0.0]),  # 3 cm: not moved
            episode("tiny", "ours", [0.3, 0.5, 0.0]),
        ]
    )
    config = _config(count=2, duration_s=20.0, seeds=1)
    out = list(episode_stock_delays(episodes, scenes.__getitem__, config))
    assert [(r["scene"], r["strategy"], r["box"]) for r in out] == [
        ("corridor", "ours", "box"),
        ("tiny", "ours", "box"),
    ]
    assert out[0]["skipped"] == "" and out[0]["seed"] == 7
    assert out[0]["moved_m"] == pytest.approx(math.hypot(3.2 - 1.8, 3.4 - 1.5))
    assert out[0]["delay_vs_origin_s"] < 0  # out of the corridor: better than where it was
    assert "room for a person" in out[1]["skipped"]  # the crowd raised SceneError
    assert math.isnan(out[1]["delay_vs_no_box_s"])


def test_bad_input() -> None:
    with pytest.raises(SceneError, match="no box 'nope'"):
        stock_pose_delay(_corridor(), "nope", MIDDLE, _config(), seed=0)
    with pytest.raises(ParamsError):
        StockDelayConfig(seeds=0)
