"""Episode speed: simulated seconds per wall-clock second, and the planning share.

Run with ``pytest tests/benchmarks --benchmark-enable``; the numbers land in the
benchmark's ``extra_info`` (real-time factor, planning share of total time). In the
normal test run each benchmark executes once, as a smoke test.
"""

from __future__ import annotations

import pytest

from namo_cli.episode import run_episode, warm_up
from namo_cli.factory import make_proposer
from namo_cli.params import Params
from namo_cli.scenes.registry import resolve_scene
from namo_cli.strategies import BypassStrategy, RemovalStrategy

pytestmark = pytest.mark.benchmark


@pytest.mark.parametrize("strategy", [BypassStrategy(), RemovalStrategy()], ids=lambda s: s.name)
def test_episode_realtime_factor(benchmark, strategy, tmp_path) -> None:
    params = Params()
    warm_up(params)
    scene = resolve_scene("b")
    proposer = make_proposer(params, tmp_path)
    record = benchmark.pedantic(
        run_episode, args=(scene, strategy, 0, params, proposer), rounds=3, iterations=1
    )
    assert record.success
    benchmark.extra_info["simulated_s"] = record.execution_s
    benchmark.extra_info["realtime_factor"] = record.execution_s / record.wall_s
    benchmark.extra_info["planning_share"] = record.planning_s / record.total_s
