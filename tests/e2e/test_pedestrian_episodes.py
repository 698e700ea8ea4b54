"""Pedestrians end to end: a busy benchmark on both tiers reaches the goal with zero
robot-person contacts, and its rows carry the people's columns."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from namo_cli.episode import run_episode
from namo_cli.factory import make_proposer, make_strategy
from namo_cli.params import Params, with_overrides
from namo_cli.people.pedestrians import PEOPLE_COLUMNS
from namo_cli.scenes.registry import resolve_scene
from stages import benchmark

BUSY = with_overrides(Params(), ["people.level=busy"])


@pytest.mark.slow
@pytest.mark.parametrize(("tier", "env"), [("simple", "f"), ("realistic", "A")])
def test_a_busy_benchmark_reaches_the_goal_without_touching_anyone(
    tmp_path: Path, tier: str, env: str
) -> None:
    benchmark.run(BUSY, tmp_path, strategies="bypass,removal", envs=env, n=1, tier=tier, workers=1)
    ep = pd.read_parquet(tmp_path / "benchmark" / "episodes.parquet")
    assert set(PEOPLE_COLUMNS) <= set(ep.columns)
    assert (ep["people"] >= 1).all()
    assert ep["success"].all(), ep[["strategy", "failure_reason"]].to_string()
    assert (ep["people_contacts"] == 0).all()
    assert (ep["people_min_gap_m"] > 0.0).all()


def test_without_people_the_rows_have_no_people_columns(tmp_path: Path) -> None:
    benchmark.run(Params(), tmp_path, strategies="bypass", envs="b", n=1, workers=1)
    ep = pd.read_parquet(tmp_path / "benchmark" / "episodes.parquet")
    assert not set(PEOPLE_COLUMNS) & set(ep.columns)


@pytest.mark.slow
@pytest.mark.parametrize(("level", "seed"), [("light", 13), ("busy", 12)])
def test_a_standoff_ends_with_the_robot_giving_way_in_a_pocket(
    tmp_path: Path, level: str, seed: int
) -> None:
    # Table V's livelocks (scene b, bypass; namo_cli/people/pocket.py): light 13, the
    # robot stood aside in the corner of the south and east corridors where the person
    # had to walk; busy 12, beside the door the person was heading for in the 1 m north
    # corridor. Both ended on the 300 s budget before the robot learned to give way.
    params = with_overrides(Params(), [f"people.level={level}"])
    strategy = make_strategy("bypass", params, tmp_path, "simple")
    record = run_episode(
        resolve_scene("b"), strategy, seed, params, make_proposer(params, tmp_path)
    )
    assert record.success, record.failure_reason
    assert record.extra["people_pockets"] >= 1
    assert record.extra["people_contacts"] == 0
