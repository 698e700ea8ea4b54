"""A removed box that physics leaves in the doorway it was pulled out of is decided about
again (simple tier too): the robot removes it a second time and reaches the goal, where it
used to stop with ``no_path_after_removal``."""

from __future__ import annotations

from pathlib import Path

import pytest

from namo_cli.episode import run_episode
from namo_cli.params import Params
from namo_cli.scenes.registry import resolve_scene
from namo_cli.stock import make_proposer
from namo_cli.strategies import RemovalStrategy

PARAMS = Params()


#: Development layouts of the doorways family (seed 9, not the benchmark set's seed 0)
#: where the first pull leaves the box caught on the jamb.
@pytest.mark.parametrize("layout", ["doorways_s9_015", "doorways_s9_026"])
def test_a_box_left_in_the_doorway_is_removed_again(layout: str) -> None:
    proposer = make_proposer(PARAMS, Path("unused"))
    rec = run_episode(resolve_scene(layout), RemovalStrategy(), 0, PARAMS, proposer)
    assert rec.success, (rec.failure_reason, rec.failure_detail)
    first, second = rec.decisions
    assert first["box"] == second["box"] == "box1"
    assert first["outcome"] == "put down in the way: re-detected, to be decided again"
    assert len(rec.removals) == 2
