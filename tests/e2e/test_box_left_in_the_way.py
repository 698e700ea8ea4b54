"""A removed box that physics leaves in the doorway it was pulled out of is decided about
again (simple tier too): the robot removes it a second time and reaches the goal, where it
used to stop with ``no_path_after_removal``.

With the pull's carrot at 0.3 m the follower cut the corners of the pull's staircase path
and caught the box on the jamb; the shipped 0.1 m keeps inside the planner's clearance.
The recovery tests keep the long carrot (and the old in-view stock test, which alone
avoids one of the two re-blocks) to make the re-block happen; the others check the
shipped follower does not re-block at all."""

from __future__ import annotations

from pathlib import Path

import pytest

from namo_cli.episode import IN_THE_WAY_M, run_episode
from namo_cli.params import Params, with_overrides
from namo_cli.scenes.registry import resolve_scene
from namo_cli.stock import make_proposer
from namo_cli.strategies import RemovalStrategy

PARAMS = Params()
#: Before the fixes: a 0.3 m carrot cuts the pull's corners, and a pose in view is tested
#: from the translated drop-off only.
CUTTING = with_overrides(PARAMS, ["sim.pull_lookahead_m=0.3", "stock.in_view_test=way_open"])


#: Development layouts of the doorways family (seed 9, not the benchmark set's seed 0)
#: where the first pull leaves the box caught on the jamb.
@pytest.mark.parametrize("layout", ["doorways_s9_015", "doorways_s9_026"])
def test_a_box_left_in_the_doorway_is_removed_again(layout: str) -> None:
    proposer = make_proposer(CUTTING, Path("unused"))
    rec = run_episode(resolve_scene(layout), RemovalStrategy(), 0, CUTTING, proposer)
    assert rec.success, (rec.failure_reason, rec.failure_detail)
    first, second = rec.decisions
    assert first["box"] == second["box"] == "box1"
    assert first["outcome"] == "put down in the way: re-detected, to be decided again"
    assert len(rec.removals) == 2


@pytest.mark.parametrize("layout", ["doorways_s9_015", "doorways_s9_026"])
def test_the_record_shows_the_way_reblocked_then_open(layout: str) -> None:
    """The removal record measures it: the first pull leaves no way, or a much longer
    one, than the stock pose would; the second leaves the way the stock pose promised."""
    proposer = make_proposer(CUTTING, Path("unused"))
    rec = run_episode(resolve_scene(layout), RemovalStrategy(), 0, CUTTING, proposer)
    first, second = rec.removals
    assert first["rest_redecided"] and not second["rest_redecided"]
    assert first["rest_path_m"] is None or (
        first["rest_path_m"] > first["rest_path_at_stock_m"] + IN_THE_WAY_M
    )
    assert second["rest_path_m"] <= 1.1 * second["rest_path_at_stock_m"]


@pytest.mark.parametrize("layout", ["doorways_s9_015", "doorways_s9_026"])
def test_the_shipped_pull_leaves_the_doorway_open(layout: str) -> None:
    """The same layouts with the shipped follower: one removal, the box at its stock
    pose, the rest of the way as the stock pose promised."""
    proposer = make_proposer(PARAMS, Path("unused"))
    rec = run_episode(resolve_scene(layout), RemovalStrategy(), 0, PARAMS, proposer)
    assert rec.success, (rec.failure_reason, rec.failure_detail)
    (removal,) = rec.removals
    assert not removal["rest_redecided"]
    assert removal["stock_error_m"] < 0.05
    assert removal["rest_path_m"] <= 1.1 * removal["rest_path_at_stock_m"]


def test_doorway_layouts_keep_the_way_open() -> None:
    """Over development layouts of the doorways family: no episode ends with
    ``no_path_after_removal``, no removal leaves the box in the way, and every removal
    leaves a rest of the way within 10 % of the one with the box at its stock pose."""
    proposer = make_proposer(PARAMS, Path("unused"))
    for k in range(0, 40, 5):
        rec = run_episode(
            resolve_scene(f"doorways_s9_{k:03d}"), RemovalStrategy(), 0, PARAMS, proposer
        )
        assert rec.failure_reason != "no_path_after_removal", k
        for removal in rec.removals:
            assert removal["success"] and not removal["rest_redecided"], k
            assert removal["rest_path_m"] <= 1.1 * removal["rest_path_at_stock_m"], k
