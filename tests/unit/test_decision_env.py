"""``namo/Decision-v0``: the checker, the reward's bookkeeping, the fallbacks, the scenes,
the observation's entries, and a policy file loaded without pickled code."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from namo_cli.errors import MissingArtifactError, ParamsError
from namo_cli.experiments.decision_env import (
    BYPASS,
    DEFAULT_SCENES,
    ENV_ID,
    N_SCALARS,
    OBSERVATION_SCALARS,
    REMOVE,
    DecisionEnv,
    DecisionEnvConfig,
    DecisionOptions,
    action_decision,
    check_training_scenes,
    register_decision_env,
)
from namo_cli.experiments.decision_policy import (
    DecisionActor,
    DecisionPolicyInfo,
    DecisionPolicyStrategy,
    add_policy_info,
    load_decision_actor,
)
from namo_cli.failures import Failure
from namo_cli.geometry.astar import GridPath
from namo_cli.params import load_params
from namo_cli.stock.proposers import StockProposal

#: A 90-ray lidar halves the simulation's cost; nothing tested here depends on the count.
FAST = load_params(None, ["sensing.lidar_rays=90"])

SCALAR = {name: k for k, (name, _, _) in enumerate(OBSERVATION_SCALARS)}
DETOUR = GridPath(np.array([[0, 0], [0, 40]]), 1.0)
STOCK = StockProposal(1.0, 2.0, 0.5, 0.1, 3)


def _play(env: DecisionEnv, action: int, seed: int) -> tuple[list[float], dict, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    rewards, done = [], False
    while not done:
        obs, reward, done, truncated, info = env.step(action)
        assert not truncated
        rewards.append(reward)
    return rewards, info, obs


def test_passes_gymnasium_env_checker() -> None:
    register_decision_env()
    cfg = DecisionEnvConfig(scenes=("doorways_s1_000",), mask_px=8)
    env = gym.make(ENV_ID, params=FAST, config=cfg)
    try:
        assert env.spec is not None and env.spec.nondeterministic  # wall-clock planning
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


def test_rewards_add_up_to_minus_the_time_after_the_first_detection() -> None:
    env = DecisionEnv(FAST, config=DecisionEnvConfig(scenes=("train_3",), mask_px=0))
    rewards, info, last = _play(env, BYPASS, seed=3)
    assert info["success"] and info["decisions"] == len(rewards) >= 1
    assert all(r < 0 for r in rewards)
    assert sum(rewards) == pytest.approx(-(info["total_s"] - info["first_detection_s"]), abs=1e-9)
    assert info["first_detection_s"] > 0 and not last.any()


def test_a_failed_episode_pays_the_penalty() -> None:
    # The alcove corridor without known-space stock poses: no detour, and its only stock
    # space is out of view.
    cfg = DecisionEnvConfig(scenes=("corridor_alcove_s1_000",), mask_px=0, failure_penalty_s=1e3)
    visible_only = load_params(None, ["sensing.lidar_rays=90", "stock.known_space=false"])
    rewards, info, _ = _play(DecisionEnv(visible_only, config=cfg), REMOVE, seed=0)
    assert not info["success"]
    assert info["failure_reason"] == Failure.NO_DETOUR_NO_STOCK.value
    assert rewards[-1] < -1e3


def test_an_action_falls_back_to_the_other_option() -> None:
    both = DecisionOptions(DETOUR, STOCK)
    assert action_decision(BYPASS, both, 0.5).action == "bypass"
    assert action_decision(BYPASS, both, 0.5).bypass_time_s == pytest.approx(2.0)
    assert action_decision(REMOVE, both, 0.5).action == "remove"
    no_detour, no_stock = DecisionOptions(None, STOCK), DecisionOptions(DETOUR, None)
    assert action_decision(BYPASS, no_detour, 0.5).action == "remove"
    assert action_decision(REMOVE, no_stock, 0.5).detour is DETOUR
    neither = action_decision(REMOVE, DecisionOptions(None, None), 0.5)
    assert neither.action == "fail" and neither.failure is Failure.NO_DETOUR_NO_STOCK


def test_evaluation_scenes_are_refused() -> None:
    check_training_scenes(DEFAULT_SCENES)
    for name in ("e", "A"):
        with pytest.raises(ParamsError, match=r"evaluation|realistic"):
            DecisionEnv(FAST, config=DecisionEnvConfig(scenes=("train_3", name)))


def test_training_and_heldout_episodes_never_share_a_seed() -> None:
    names = ("train_3", "doorways_s1_000")
    train = DecisionEnv(FAST, config=DecisionEnvConfig(scenes=names, mask_px=0))
    held = DecisionEnv(FAST, config=DecisionEnvConfig(scenes=names, mask_px=0, heldout=True))
    try:
        a_obs, a = train.reset(seed=5)
        b_obs, b = train.reset(seed=5)
        assert a == b and np.array_equal(a_obs, b_obs)
        _, c = held.reset(seed=5)
        assert a["episode_seed"] % 2 == 0 and c["episode_seed"] % 2 == 1
    finally:
        train.close()
        held.close()


def test_observation_entries_agree_with_each_other() -> None:
    env = DecisionEnv(FAST, config=DecisionEnvConfig(scenes=("train_3",), mask_px=40))
    try:
        obs, _ = env.reset(seed=1)
        assert obs in env.observation_space
        s = obs[:N_SCALARS]
        speed = env.params.robot.speed_mps
        assert s[SCALAR["has_detour"]] == 1.0 and s[SCALAR["has_stock"]] == 1.0
        detour_m = 10.0 * s[SCALAR["detour_length"]]
        assert detour_m == pytest.approx(
            10.0 * s[SCALAR["path_length"]] * s[SCALAR["detour_ratio"]]
        )
        assert 60.0 * s[SCALAR["bypass_time"]] == pytest.approx(detour_m / speed, rel=1e-5)
        # A detour round a box is longer than the way through it.
        assert s[SCALAR["detour_ratio"]] > 1.0
        masks = obs[N_SCALARS:].reshape(3, 40, 40)
        assert set(np.unique(masks)) <= {0.0, 1.0}
        assert masks[0].any() and masks[1].any() and masks[2].any()
        # The stock pose is elsewhere than the box.
        assert not np.array_equal(masks[1], masks[2])
    finally:
        env.close()


def _policy_zip(path: Path, actor: DecisionActor, info: DecisionPolicyInfo) -> None:
    """A file laid out as SB3 saves an MlpPolicy (critic weights beside the actor's)."""
    state = {
        k if k.startswith("action_net.") else f"mlp_extractor.{k}": v
        for k, v in actor.state_dict().items()
    }
    state["value_net.weight"] = torch.zeros(1, 8)
    buffer = io.BytesIO()
    torch.save(state, buffer)
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("policy.pth", buffer.getvalue())
    add_policy_info(path, info)


def test_a_policy_file_loads_its_weights_only(tmp_path: Path) -> None:
    info = DecisionPolicyInfo(
        net_arch=(8,),
        activation="tanh",
        mask_px=0,
        mask_resolution_m=0.225,
        scalars=tuple(SCALAR),
    )
    torch.manual_seed(0)
    actor = DecisionActor(N_SCALARS, (8,), "tanh")
    _policy_zip(tmp_path / "policy.zip", actor, info)
    loaded, got = load_decision_actor(tmp_path / "policy.zip")
    assert got == info
    x = torch.rand(5, N_SCALARS)
    assert torch.allclose(loaded(x), actor(x))
    strategy = DecisionPolicyStrategy.load(tmp_path / "policy.zip")
    assert strategy.action(x[0].numpy()) == int(torch.argmax(actor(x[:1])[0]))

    other = DecisionPolicyInfo(**{**info.__dict__, "scalars": ("something_else",)})
    _policy_zip(tmp_path / "other.zip", actor, other)
    with pytest.raises(MissingArtifactError, match="another observation layout"):
        load_decision_actor(tmp_path / "other.zip")
    (tmp_path / "bad.zip").write_bytes(b"not a zip")
    with pytest.raises(MissingArtifactError, match="unreadable"):
        load_decision_actor(tmp_path / "bad.zip")
    with pytest.raises(MissingArtifactError, match="missing"):
        load_decision_actor(tmp_path / "absent.zip")
