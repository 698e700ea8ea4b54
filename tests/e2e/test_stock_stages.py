"""train-stock then eval-stock on tiny budgets: artifacts written, policies reload."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO

from namo_cli.errors import MissingArtifactError
from namo_cli.params import load_params
from namo_cli.stock.env import StockRegionEnv
from namo_cli.stock.rl import load_rl_proposer, policy_path
from stages import eval_stock, train_stock

TINY = [
    "train_stock.situations=24",
    "train_stock.procedural_maps=2",
    "train_stock.validation_situations=8",
    "train_stock.n_envs=2",
    "train_stock.n_steps=64",
    "train_stock.batch_size=64",
    "train_stock.n_epochs=1",
    "train_stock.validate_every_steps=128",
    "train_stock.checkpoint_every_steps=128",
    "train_stock.jobs=1",
    "eval_stock.heldout_maps=2",
]


def test_eval_without_policies_names_train_stock(artifacts_root: Path) -> None:
    with pytest.raises(MissingArtifactError, match="namo train-stock"):
        eval_stock.run(load_params(None, TINY), artifacts_root, n=2, heldout_n=0)


@pytest.mark.slow
def test_train_then_eval_tiny(artifacts_root: Path) -> None:
    params = load_params(None, TINY)
    summary = train_stock.run(params, artifacts_root, steps=256)
    stock = artifacts_root / "stock"
    assert {(p["config"], p["variant"]) for p in summary["policies"]} == {
        (c, v) for c in ("paper", "improved") for v in ("scost", "noscost")
    }
    for config in ("paper", "improved"):
        for social in (True, False):
            assert policy_path(artifacts_root, config, social).is_file()
        assert list((stock / config / "checkpoints").glob("*.zip"))
    curves = pd.read_parquet(stock / "curves.parquet")
    assert set(curves["kind"]) == {"rollout", "validation"}
    assert (stock / "training_curves.png").stat().st_size > 0
    assert (stock / "meta.train-stock.json").is_file()

    # Reload: our weights-only loader and SB3's own agree on the actions.
    proposer = load_rl_proposer(policy_path(artifacts_root, "improved", True))
    assert proposer.info.masked and proposer.info.step_px == params.train_stock.improved.step_px
    sb3 = MaskablePPO.load(policy_path(artifacts_root, "improved", True), device="cpu")
    paper_sb3 = PPO.load(policy_path(artifacts_root, "paper", False), device="cpu")
    assert paper_sb3.num_timesteps >= 256
    obs = StockRegionEnv().observation_space.sample()
    with torch.no_grad():
        ours = int(torch.argmax(proposer.actor(torch.from_numpy(obs).unsqueeze(0))))
    theirs, _ = sb3.predict(obs, deterministic=True, action_masks=np.ones(4, dtype=bool))
    assert ours == int(theirs)

    result = eval_stock.run(params, artifacts_root, n=4, heldout_n=4)
    table = pd.read_parquet(stock / "table1.parquet")
    assert len(table) == 2 * 2 * 6  # sets x configurations x methods
    assert (table["invalid"] == 0).all()
    assert table["apt_s"].gt(0).all()
    text = (stock / "table1.md").read_text()
    for needle in ("RL (w scost)", "Search method (w scost)", "1.32", "## Targets", "Verdict"):
        assert needle in text
    assert (stock / "footprints.png").stat().st_size > 0
    assert result["n"] == 4 and "verdict" in result
