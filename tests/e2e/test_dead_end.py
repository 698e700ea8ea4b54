"""A dead end takes back the bypass decisions that led into it.

A corridor with box 1 in it (an alcove beside it) and a loop over the top, closed by box 2
with no room to put it: detour-first goes round box 1 by the loop, meets box 2 with
neither a detour nor a stock pose, and used to fail there. It now takes back the bypass
of box 1, returns, and removes box 1 into the alcove. The oracle, which drives the
episode itself, plays on after a dead end in the same way.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from namo_cli.episode import EpisodeRecord, EpisodeRunner, run_episode
from namo_cli.oracle import OracleStrategy
from namo_cli.params import Params
from namo_cli.scenes.raster import validate_scene
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.stock import make_proposer
from namo_cli.strategies import DetourFirstStrategy, RemovalStrategy

PARAMS = Params()
DEAD_END = Scene(
    "dead_end",
    "custom",
    8.0,
    5.6,
    Rect(0.25, 1.5, 0.65, 1.9),
    Rect(7.35, 1.5, 7.75, 1.9),
    (
        Rect(0, 0, 3.4, 1.0),  # below the 1.4 m corridor, with an alcove x 3.4-4.4
        Rect(4.4, 0, 8, 1.0),
        Rect(3.4, 0, 4.4, 0.3),
        Rect(0.9, 2.4, 7.1, 3.5),  # between the corridor and the 0.9 m loop
        Rect(0, 4.4, 8, 5.6),
    ),
    (MovableBox("box1", 3.9, 1.7, 0.5, 0.5), MovableBox("box2", 4.0, 3.95, 0.6, 0.6)),
    "a loop round box 1, closed by box 2",
)


def test_the_layout_is_what_the_test_needs() -> None:
    validate_scene(DEAD_END, PARAMS.robot.radius_m, PARAMS.grid.resolution_m)


def test_a_dead_end_takes_back_the_bypass_and_the_robot_removes_the_first_box() -> None:
    proposer = make_proposer(PARAMS, Path("unused"))
    rec = run_episode(DEAD_END, DetourFirstStrategy(), 0, PARAMS, proposer)
    assert rec.success, (rec.failure_reason, rec.failure_detail)
    steps = [(d["box"], d["action"]) for d in rec.decisions]
    assert steps == [("box1", "bypass"), ("box2", "fail"), ("box1", "remove")]
    assert rec.decisions[1]["fallback"] == "dead end: bypass decisions taken back (box1)"
    # Removal would have gone straight for box 1: the detour into the dead end costs time.
    direct = run_episode(DEAD_END, RemovalStrategy(), 0, PARAMS, proposer)
    assert direct.success and direct.execution_s < rec.execution_s


class _BypassThenOracle:
    """Bypasses the first box as detour-first does, then lets the oracle play the rest."""

    name = "oracle"

    def play(self, runner: EpisodeRunner) -> EpisodeRecord:
        detection = runner.advance()
        assert detection is not None
        runner.apply(detection, DetourFirstStrategy().decide(detection, runner.context))
        return OracleStrategy().play(runner)


def test_the_oracle_plays_on_after_a_dead_end() -> None:
    proposer = make_proposer(PARAMS, Path("unused"))
    rec = run_episode(DEAD_END, _BypassThenOracle(), 0, PARAMS, proposer)
    assert rec.success, (rec.failure_reason, rec.failure_detail)
    steps = [(d["box"], d["action"]) for d in rec.decisions]
    assert steps == [("box1", "bypass"), ("box2", "fail"), ("box1", "remove")]


class _StopsAtTheFirstBox:
    """Drives the runner itself and returns at the first detection: a broken plug-in."""

    name = "stops_early"

    def play(self, runner: EpisodeRunner) -> EpisodeRecord:
        runner.advance()
        return runner.record


def test_a_strategy_that_stops_before_the_end_is_an_error_not_a_failure() -> None:
    proposer = make_proposer(PARAMS, Path("unused"))
    with pytest.raises(RuntimeError, match="stops_early"):
        run_episode(DEAD_END, _StopsAtTheFirstBox(), 0, PARAMS, proposer)
