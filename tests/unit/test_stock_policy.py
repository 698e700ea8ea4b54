"""The policy networks (appendix B) and the two learning rates."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO
from torch import nn

from namo_cli.geometry.grid import GridSpec
from namo_cli.stock.env import StockRegionEnv
from namo_cli.stock.policy import (
    GroupScaledAdam,
    ImprovedExtractor,
    MaskableTwoRatePolicy,
    PaperExtractor,
    TwoRatePolicy,
    actor_network,
    actor_state_dict,
    policy_kwargs,
)
from namo_cli.stock.situation import StockSituation
from namo_cli.stock.situations import bank_from_situations


def space(w: int = 80) -> gym.spaces.Box:
    return gym.spaces.Box(0, 255, (3, w, w), np.uint8)


def tiny_bank():
    spec = GridSpec((160, 160), 0.025)
    path = np.zeros(spec.shape, dtype=bool)
    path[70:91, :] = True
    situation = StockSituation(
        spec=spec,
        visible=np.ones(spec.shape, dtype=bool),
        path_dilated=path,
        box_pose=(*spec.cell_to_world(80, 80), 0.0),
        box_size_m=(0.4, 0.4),
        social_cost=np.zeros(spec.shape),
        robot_xy_m=(0.5, 2.0),
    )
    return bank_from_situations([situation])


def test_paper_extractor_is_appendix_b() -> None:
    net = PaperExtractor(space(), features_dim=64)
    convs = [m for m in net.cnn if isinstance(m, nn.Conv2d)]
    assert [(c.kernel_size, c.stride, c.out_channels) for c in convs] == [
        ((5, 5), (2, 2), 16),
        ((3, 3), (2, 2), 32),
    ]
    assert sum(isinstance(m, nn.MaxPool2d) for m in net.cnn) == 2
    assert sum(isinstance(m, nn.ReLU) for m in net.cnn) == 2
    # 80 -> conv 38 -> pool 19 -> conv 9 -> pool 4: 32 x 4 x 4, not the printed 128.
    assert net.n_flatten == 512
    assert net(torch.zeros(2, 3, 80, 80)).shape == (2, 64)


def test_flattened_size_follows_the_input() -> None:
    assert PaperExtractor(space(64)).n_flatten == 32 * 3 * 3
    assert ImprovedExtractor(space(80)).n_flatten == 32 * 10 * 10
    assert ImprovedExtractor(space(64)).n_flatten == 32 * 8 * 8
    assert ImprovedExtractor(space(), 128)(torch.zeros(1, 3, 80, 80)).shape == (1, 128)


def test_group_scaled_adam_applies_each_groups_rate() -> None:
    a, b = nn.Parameter(torch.zeros(3)), nn.Parameter(torch.zeros(3))
    opt = GroupScaledAdam(
        [{"params": [a], "lr_scale": 1.0}, {"params": [b], "lr_scale": 10.0 / 3.0}], lr=3e-4
    )
    (a.sum() + b.sum()).backward()
    opt.step()
    # Adam's first step moves each weight by its rate (times the gradient's sign).
    assert torch.allclose(a, torch.full((3,), -3e-4), atol=1e-7)
    assert torch.allclose(b, torch.full((3,), -1e-3), atol=1e-7)
    assert [g["lr"] for g in opt.param_groups] == [3e-4, 3e-4]  # the schedule is untouched


@pytest.mark.parametrize("shared", [True, False])
def test_policy_has_actor_and_critic_groups_at_their_rates(shared: bool) -> None:
    env = StockRegionEnv(tiny_bank())
    model = PPO(
        TwoRatePolicy,
        env,
        learning_rate=3e-4,
        n_steps=8,
        batch_size=8,
        policy_kwargs=policy_kwargs("paper", 64, shared, 1e-3 / 3e-4),
        device="cpu",
    )
    policy = model.policy
    opt = policy.optimizer
    assert isinstance(opt, GroupScaledAdam)
    actor, critic = opt.param_groups
    assert actor["lr_scale"] == 1.0 and critic["lr_scale"] == pytest.approx(1e-3 / 3e-4)
    ids = [id(p) for g in opt.param_groups for p in g["params"]]
    assert sorted(ids) == sorted(id(p) for p in policy.parameters())  # a partition
    critic_ids = {id(p) for p in critic["params"]}
    assert all(id(p) in critic_ids for p in policy.value_net.parameters())
    assert all(id(p) not in critic_ids for p in policy.action_net.parameters())
    vf_in_critic = all(id(p) in critic_ids for p in policy.vf_features_extractor.parameters())
    assert vf_in_critic == (not shared)


def test_maskable_policy_builds_the_same_groups() -> None:
    env = StockRegionEnv(tiny_bank())
    model = MaskablePPO(
        MaskableTwoRatePolicy,
        env,
        n_steps=8,
        batch_size=8,
        policy_kwargs=policy_kwargs("improved", 32, True, 2.0),
        device="cpu",
    )
    assert [g["lr_scale"] for g in model.policy.optimizer.param_groups] == [1.0, 2.0]


def test_actor_network_reproduces_the_policy_logits() -> None:
    env = StockRegionEnv(tiny_bank())
    model = PPO(
        TwoRatePolicy,
        env,
        n_steps=8,
        batch_size=8,
        policy_kwargs=policy_kwargs("paper", 64, False, 1.0),
        device="cpu",
        seed=0,
    )
    actor = actor_network(env.observation_space, "paper", 64)
    actor.load_state_dict(actor_state_dict(model.policy))
    obs, _ = env.reset(seed=0)
    batch = torch.from_numpy(obs).unsqueeze(0)
    with torch.no_grad():
        expected = model.policy.get_distribution(batch.float()).distribution.logits
        got = torch.log_softmax(actor(batch), dim=-1)
    assert torch.allclose(got, expected, atol=1e-5)
