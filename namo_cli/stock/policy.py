"""The stock-region policy network (appendix B) and its two configurations.

* :class:`PaperExtractor`, appendix B as printed: Conv2d(kernel 5, stride 2, 16) + ReLU
  + max-pool 2, Conv2d(3, 2, 32) + ReLU + max-pool 2, FC 64 + ReLU; the action head
  FC(64 -> 4) is SB3's ``action_net``. The printed FC(1) input of 128 does not follow
  from an 80 x 80 input without padding (it gives 32 x 4 x 4 = 512), so the flattened
  size is computed from the observation space, never hard-coded.
* :class:`ImprovedExtractor`: a 4 px patchify convolution and a strided one, no pooling,
  ending on a 10 x 10 grid of 8 px cells (the paper's ends on 4 x 4 cells of 20 px,
  coarser than the 12-20 px box it must place), then FC ``features_dim``.

Appendix B gives the actor a learning rate of 3e-4 and the critic 1e-3. SB3 builds one
optimizer over all parameters and resets every group's rate to the schedule's value at
each update, so :class:`GroupScaledAdam` carries each group's ratio to the schedule
(``lr_scale``) and applies it at each step: the actor (its encoder, its head) at the
schedule's ``actor_lr``, the critic (its encoder, the value head) at ``critic_lr``. With a
shared encoder (``share_features_extractor``, the default of both configurations: two
encoders double the training cost, past the 30-minute budget on two cores) the encoder is
in the actor's group and only the value head runs at ``critic_lr``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn


def _channels_last(x: torch.Tensor) -> torch.Tensor:
    """NHWC memory layout: oneDNN's max-pooling is ~4x faster in it on this CPU."""
    return x.contiguous(memory_format=torch.channels_last)


def _flat_size(cnn: nn.Module, observation_space: gym.spaces.Box) -> int:
    """Number of features ``cnn`` makes from one observation (a dry run)."""
    with torch.no_grad():
        return int(cnn(torch.zeros((1, *observation_space.shape))).shape[1])


class PaperExtractor(BaseFeaturesExtractor):
    """Appendix B's encoder: two conv + max-pool stages, then FC ``features_dim`` (64)."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 64) -> None:
        super().__init__(observation_space, features_dim)
        channels = observation_space.shape[0]
        self.cnn = nn.Sequential(
            nn.Conv2d(channels, 16, kernel_size=5, stride=2),
            nn.ReLU(),
            nn.MaxPool2d(2),
            nn.Conv2d(16, 32, kernel_size=3, stride=2),
            nn.ReLU(),
            nn.MaxPool2d(2),
            nn.Flatten(),
        )
        self.n_flatten = _flat_size(self.cnn, observation_space)
        self.linear = nn.Sequential(nn.Linear(self.n_flatten, features_dim), nn.ReLU())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.linear(self.cnn(_channels_last(observations)))


class ImprovedExtractor(BaseFeaturesExtractor):
    """Resolution-keeping encoder: 4 px patches -> a 10 x 10 grid of 8 px cells, then FC.

    The first convolution is a patchify layer (kernel = stride = 4, 32 filters for the
    48 binary inputs of a patch), so nothing below 4 px is pooled away before the
    network has seen it; the second (3 x 3, stride 2) leaves 8 px cells, finer than the
    12-20 px box, at about half the cost of appendix B's encoder per training sample.
    """

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 128) -> None:
        super().__init__(observation_space, features_dim)
        channels = observation_space.shape[0]
        self.cnn = nn.Sequential(
            nn.Conv2d(channels, 32, kernel_size=4, stride=4),
            nn.ReLU(),
            nn.Conv2d(32, 32, kernel_size=3, stride=2, padding=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        self.n_flatten = _flat_size(self.cnn, observation_space)
        self.linear = nn.Sequential(nn.Linear(self.n_flatten, features_dim), nn.ReLU())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.linear(self.cnn(_channels_last(observations)))


#: Encoder name (``train_stock.<config>.encoder``) -> class.
EXTRACTORS: dict[str, type[BaseFeaturesExtractor]] = {
    "paper": PaperExtractor,
    "improved": ImprovedExtractor,
}


class GroupScaledAdam(torch.optim.Adam):
    """Adam whose parameter groups run at ``lr_scale`` x the scheduled rate.

    SB3 writes the schedule's rate into every group before each update; the scale is
    applied only for the duration of :meth:`step`, so the schedule stays SB3's.
    """

    @torch.no_grad()
    def step(self, closure: Any = None) -> Any:  # type: ignore[override]
        scheduled = [group["lr"] for group in self.param_groups]
        for group in self.param_groups:
            group["lr"] = group["lr"] * group.get("lr_scale", 1.0)
        try:
            return super().step(closure)
        finally:
            for group, lr in zip(self.param_groups, scheduled, strict=True):
                group["lr"] = lr


def _actor_critic_groups(policy: ActorCriticPolicy, critic_lr_scale: float) -> list[dict]:
    """Parameter groups: the actor's at scale 1, the critic's at ``critic_lr_scale``."""
    actor = list(policy.pi_features_extractor.parameters())
    actor += list(policy.mlp_extractor.policy_net.parameters())
    actor += list(policy.action_net.parameters())
    critic = list(policy.mlp_extractor.value_net.parameters())
    critic += list(policy.value_net.parameters())
    if not policy.share_features_extractor:
        critic += list(policy.vf_features_extractor.parameters())
    listed = {id(p) for p in actor + critic}
    if len(listed) != len(actor) + len(critic) or any(
        id(p) not in listed for p in policy.parameters()
    ):
        raise RuntimeError("actor and critic parameter groups do not partition the policy")
    return [
        {"params": actor, "lr_scale": 1.0},
        {"params": critic, "lr_scale": critic_lr_scale},
    ]


class TwoRatePolicy(ActorCriticPolicy):
    """SB3's actor-critic policy with appendix B's two learning rates (PPO)."""

    def __init__(self, *args: Any, critic_lr_scale: float = 1.0, **kwargs: Any) -> None:
        self.critic_lr_scale = float(critic_lr_scale)
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self.optimizer = GroupScaledAdam(
            _actor_critic_groups(self, self.critic_lr_scale),
            lr=lr_schedule(1),
            **self.optimizer_kwargs,
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["critic_lr_scale"] = self.critic_lr_scale
        return data


class MaskableTwoRatePolicy(MaskableActorCriticPolicy):
    """sb3-contrib's maskable actor-critic policy with the two learning rates."""

    def __init__(self, *args: Any, critic_lr_scale: float = 1.0, **kwargs: Any) -> None:
        self.critic_lr_scale = float(critic_lr_scale)
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self.optimizer = GroupScaledAdam(
            _actor_critic_groups(self, self.critic_lr_scale),
            lr=lr_schedule(1),
            **self.optimizer_kwargs,
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["critic_lr_scale"] = self.critic_lr_scale
        return data


def policy_kwargs(
    encoder: str, features_dim: int, share_features_extractor: bool, critic_lr_scale: float
) -> dict[str, Any]:
    """SB3 ``policy_kwargs`` of a configuration: the encoder, no hidden MLP layers.

    The encoder's FC is FC(1) of appendix B, SB3's ``action_net`` its FC(2).
    """
    return {
        "features_extractor_class": EXTRACTORS[encoder],
        "features_extractor_kwargs": {"features_dim": features_dim},
        "net_arch": {"pi": [], "vf": []},
        "share_features_extractor": share_features_extractor,
        "critic_lr_scale": critic_lr_scale,
    }


class ActorNetwork(nn.Module):
    """The actor alone, for inference: encoder + action head -> ``(B, 4)`` logits.

    Observations are ``(B, 3, W, W)`` uint8 (or float in 0..255); scaled by 1/255 as
    SB3 does for image spaces.
    """

    def __init__(self, encoder: BaseFeaturesExtractor, action_net: nn.Linear) -> None:
        super().__init__()
        self.encoder = encoder
        self.action_net = action_net

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.action_net(self.encoder(observations.float() / 255.0))


def actor_network(
    observation_space: gym.spaces.Box, encoder: str, features_dim: int, n_actions: int = 4
) -> ActorNetwork:
    """An untrained :class:`ActorNetwork` of a configuration (weights loaded after)."""
    return ActorNetwork(
        EXTRACTORS[encoder](observation_space, features_dim), nn.Linear(features_dim, n_actions)
    )


def actor_state_dict(policy: ActorCriticPolicy) -> dict[str, torch.Tensor]:
    """The actor's weights of a trained SB3 policy, keyed as :class:`ActorNetwork`'s."""
    out = {f"encoder.{k}": v for k, v in policy.pi_features_extractor.state_dict().items()}
    out.update({f"action_net.{k}": v for k, v in policy.action_net.state_dict().items()})
    return out
