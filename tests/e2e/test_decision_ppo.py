"""A tiny PPO run on ``namo/Decision-v0``, and its policy deciding as a plug-in strategy.

The budget (128 decisions, two PPO updates, a 90-ray lidar to halve the simulation's
cost) measures nothing; the test checks the pipeline: training writes a policy file, the
file loads without pickled code, and the benchmark's plug-in path builds the strategy
that then decides every detection of an episode. ~1 min of one core: marked slow.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from namo_cli.episode import run_episode
from namo_cli.experiments.decision_env import DecisionEnvConfig
from namo_cli.experiments.decision_policy import DecisionPolicyStrategy, decision_policy_path
from namo_cli.experiments.decision_training import (
    DecisionTrainingConfig,
    baseline_policies,
    evaluate_decision_policies,
    train_decision_policy,
)
from namo_cli.factory import make_strategy
from namo_cli.params import load_params
from namo_cli.scenes.registry import resolve_scene
from namo_cli.stock.proposers import SearchProposer

pytestmark = pytest.mark.slow

SCENES = ("doorways_s1_000", "doorways_s1_001")


def test_tiny_ppo_run_gives_a_strategy_that_decides(artifacts_root: Path) -> None:
    params = load_params(None, ["sensing.lidar_rays=90"])
    path = decision_policy_path(artifacts_root)
    summary = train_decision_policy(
        params,
        SCENES,
        128,
        0,
        path,
        env_config=DecisionEnvConfig(mask_px=8),
        config=DecisionTrainingConfig(n_steps=64, batch_size=32, n_epochs=2),
    )
    assert summary["steps"] >= 128 and path.is_file()
    curve = summary["training"]
    assert len(curve) >= 20 and all(row["return"] < 0 for row in curve)
    assert [row["steps"] for row in curve] == sorted(row["steps"] for row in curve)

    # The benchmark's plug-in path: `--strategies <module>:<Class>` with from_params.
    reference = "namo_cli.experiments.decision_policy:DecisionPolicyStrategy"
    strategy = make_strategy(reference, params, artifacts_root)
    assert isinstance(strategy, DecisionPolicyStrategy) and strategy.info.mask_px == 8
    assert strategy.info.steps_trained == summary["steps"]
    st = params.stock
    proposer = SearchProposer(window_px=st.search_window_px, social_weight_m=st.social_weight_m)
    record = run_episode(resolve_scene("doorways_s1_002"), strategy, 0, params, proposer)
    assert record.success, record.failure_reason
    assert record.decisions and all(d["reason"].startswith("policy:") for d in record.decisions)
    assert record.planning_breakdown_s["cost_estimation"] > 0

    result = evaluate_decision_policies(
        params,
        {"policy": strategy.action, **baseline_policies()},
        SCENES[:1],
        2,
        7,
        DecisionEnvConfig(mask_px=8),
    )
    assert {result[k]["n"] for k in ("policy", "always_bypass", "always_remove")} == {2}
    assert result["always_remove"]["remove_share"] == 1.0
    assert "policy - always_bypass" in result["paired"]
