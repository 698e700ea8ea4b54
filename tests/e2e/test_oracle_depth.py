"""The oracle's search depth: exhaustive below ``max_depth``, then finished by priority
removal and by detour-first, the faster kept."""

from __future__ import annotations

from pathlib import Path

import pytest

from namo_cli.episode import EpisodeRecord, run_episode
from namo_cli.oracle import OracleStrategy
from namo_cli.params import Params
from namo_cli.scenes.registry import resolve_scene
from namo_cli.stock import make_proposer
from namo_cli.strategies import DetourFirstStrategy, RemovalStrategy

PARAMS = Params()
SEED = 1


def episode(strategy) -> EpisodeRecord:
    scene = resolve_scene("f")  # two boxes: box 1 with a long detour, box 2 a short one
    return run_episode(scene, strategy, SEED, PARAMS, make_proposer(PARAMS, Path("unused")))


@pytest.fixture(scope="module")
def classics() -> dict[str, EpisodeRecord]:
    return {s.name: episode(s) for s in (RemovalStrategy(), DetourFirstStrategy())}


def test_depth_zero_is_the_better_of_removal_and_detour_first(classics) -> None:
    record = episode(OracleStrategy(max_depth=0))
    best = min(classics.values(), key=lambda r: r.execution_s)
    assert record.success and record.execution_s == best.execution_s
    assert record.decisions[0]["reason"].startswith("oracle depth limit: finished by")
    assert set(record.decisions[0]["oracle_continuation_totals_s"]) == set(classics)


def test_a_deeper_search_is_never_slower(classics) -> None:
    shallow = episode(OracleStrategy(max_depth=0))
    deep = episode(OracleStrategy(max_depth=1))
    full = episode(OracleStrategy())
    assert full.execution_s <= deep.execution_s <= shallow.execution_s
    # f's two boxes: depth 1 searches the first decision, the second is finished.
    assert "oracle_totals_s" in deep.decisions[0]
    assert deep.decisions[-1]["reason"].startswith("oracle depth limit")
    assert full.execution_s < max(r.execution_s for r in classics.values())
