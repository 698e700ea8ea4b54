"""Stage ``train-decision``: PPO on ``namo/Decision-v0`` (beyond the paper).

Trains a decision policy (bypass or remove at each detection) on training layouts and
layout families only, evaluates it on held-out episodes against always-bypass and
always-remove, and writes ``artifacts/decision/policy.zip``, ``summary.json`` and
``curve.png``. The trained policy then runs as a strategy:
``--strategies namo_cli.experiments.decision_policy:DecisionPolicyStrategy``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from namo_cli.artifacts import ArtifactPaths
from namo_cli.errors import ParamsError
from namo_cli.params import Params

STAGE = "train-decision"


def run(params: Params, root: Path, steps: int = 1280, eval_episodes: int = 90) -> dict[str, Any]:
    """Train and evaluate the decision policy; return the summary.

    Args:
        params: Parameters (the episodes' robot, sensing, sim and stock sections).
        root: Artifacts root; writes under ``<root>/decision/``.
        steps: PPO steps (decisions); ~7 min of one core for the default.
        eval_episodes: Held-out episodes of the final comparison.

    Raises:
        ParamsError: ``steps`` or ``eval_episodes`` below 1.
    """
    if steps < 1 or eval_episodes < 1:
        raise ParamsError("train-decision: --steps and --eval-episodes must be at least 1")
    from namo_cli.experiments.decision_training import run_decision_experiment

    out_dir = ArtifactPaths(root).stage_dir(STAGE)
    return run_decision_experiment(
        params, out_dir, steps=steps, seed=params.seed, eval_episodes=eval_episodes
    )
