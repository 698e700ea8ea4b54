"""Pedestrians end to end: a busy benchmark on both tiers reaches the goal with zero
robot-person contacts, and its rows carry the people's columns."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from namo_cli.params import Params, with_overrides
from namo_cli.people.pedestrians import PEOPLE_COLUMNS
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
