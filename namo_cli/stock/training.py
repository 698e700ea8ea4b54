"""Training of the stock-region policy with PPO (III-B, appendix B): one pure function.

:func:`train_policy` takes a configuration, a situation bank and a budget, and returns
the trained SB3 model and its training curve; it writes nothing but the checkpoints it
is asked for (the stage writes the artifacts). ``paper`` runs SB3's PPO on every
situation; ``improved`` runs sb3-contrib's MaskablePPO on the situations that admit a
valid pose within N moves (the environment's ``action_masks`` in training, the same
masks at use). A ``w scost`` policy's success step pays ``-terminal_social_weight x``
the final pose's social cost (0 for ``paper``: eq. 1 as printed; 10 for ``improved``);
``w/o scost`` never sees it.

The curve has one row per rollout (episode reward, success and refusal rates of the
training episodes, speed) and, every ``validate_every_steps``, the deterministic success
rate on held-out validation situations that admit a valid pose (the rollout the RL
proposer uses).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from namo_cli.artifacts import atomic_path
from namo_cli.params import Params, StockPolicyParams
from namo_cli.stock.env import LocalSituation
from namo_cli.stock.policy import (
    ActorNetwork,
    MaskableTwoRatePolicy,
    TwoRatePolicy,
    policy_kwargs,
)
from namo_cli.stock.rl import PolicyInfo, add_policy_info, rollout
from namo_cli.stock.situations import SituationBank


@dataclass(frozen=True)
class PolicyConfig:
    """A configuration resolved against the shared ``stock`` parameters.

    Attributes:
        name: ``paper`` or ``improved``.
        section: Its ``train_stock.<name>`` parameters.
        step_px: One move [px] (``stock.step_px`` unless the section sets its own).
        max_steps: ``N``.
        window_px: Observation side [px].
    """

    name: str
    section: StockPolicyParams
    step_px: int
    max_steps: int
    window_px: int

    @property
    def masked(self) -> bool:
        return self.section.algorithm == "maskable_ppo"

    @property
    def mask_revisits(self) -> bool:
        return self.masked and self.section.mask_revisits

    def terminal_social_weight(self, social: bool) -> float:
        """The success step's weight on the final pose's social cost (0 w/o scost)."""
        return float(self.section.terminal_social_weight) if social else 0.0

    def info(self, social: bool, steps_trained: int) -> PolicyInfo:
        """What the policy file records."""
        return PolicyInfo(
            config=self.name,
            social=social,
            encoder=self.section.encoder,
            features_dim=self.section.features_dim,
            masked=self.masked,
            step_px=self.step_px,
            max_steps=self.max_steps,
            window_px=self.window_px,
            steps_trained=steps_trained,
            mask_revisits=self.mask_revisits,
            terminal_social_weight=self.terminal_social_weight(social),
        )


def resolve_config(params: Params, name: str) -> PolicyConfig:
    """The configuration ``name`` (``paper`` or ``improved``) of ``params``."""
    section: StockPolicyParams = getattr(params.train_stock, name)
    step = section.step_px if section.step_px is not None else params.stock.step_px
    return PolicyConfig(name, section, step, params.stock.max_steps, params.stock.window_px)


def steps_to_valid(bank: SituationBank, config: PolicyConfig) -> np.ndarray:
    """``(n,) int``: fewest moves to a valid pose per situation, -1 beyond N (exact BFS)."""
    out = np.empty(len(bank), dtype=np.int64)
    for k in range(len(bank)):
        local = LocalSituation.from_situation(
            bank.situation(k), config.step_px, config.max_steps, config.window_px
        )
        d = local.steps_to_valid()
        out[k] = -1 if d is None else d
    return out


def validation_success(
    actor: ActorNetwork, bank: SituationBank, indices: np.ndarray, config: PolicyConfig
) -> float:
    """Deterministic success rate of the rollout on ``bank``'s situations ``indices``."""
    if indices.size == 0:
        return float("nan")
    wins = 0
    for k in indices:
        local = LocalSituation.from_situation(
            bank.situation(int(k)), config.step_px, config.max_steps, config.window_px
        )
        offset, _ = rollout(actor, local, config.masked, config.mask_revisits)
        wins += offset is not None
    return wins / indices.size


class _CurveCallback(BaseCallback):
    """Records the curve, advances the progress bar, writes rolling checkpoints."""

    def __init__(
        self,
        config: PolicyConfig,
        validation: tuple[SituationBank, np.ndarray] | None,
        validate_every: int,
        checkpoint_dir: Path | None,
        checkpoint_every: int,
        social: bool,
        advance: Callable[..., None] | None,
    ) -> None:
        super().__init__()
        self.config = config
        self.validation = validation
        self.validate_every = validate_every
        self.checkpoint_dir = checkpoint_dir
        self.checkpoint_every = checkpoint_every
        self.social = social
        self.advance = advance
        self.rows: list[dict[str, Any]] = []
        self._next_validation = 0
        self._next_checkpoint = checkpoint_every
        self._refused = 0
        self._steps = 0
        self._episodes = 0
        self._successes = 0
        self._t0 = time.perf_counter()
        self._last_success = float("nan")

    def _actor(self) -> ActorNetwork:
        policy = self.model.policy
        return ActorNetwork(policy.pi_features_extractor, policy.action_net)

    def _validate(self) -> None:
        if self.validation is None:
            return
        policy = self.model.policy
        policy.set_training_mode(False)
        self._last_success = validation_success(self._actor(), *self.validation, self.config)
        self.rows.append(
            {
                "timesteps": int(self.num_timesteps),
                "kind": "validation",
                "validation_success": self._last_success,
                "wall_s": time.perf_counter() - self._t0,
            }
        )

    def _on_training_start(self) -> None:
        self._validate()
        self._next_validation = self.validate_every

    def _on_step(self) -> bool:
        infos = self.locals["infos"]
        dones = self.locals["dones"]
        for info, done in zip(infos, dones, strict=True):
            self._refused += bool(info.get("refused", False))
            if done:
                self._episodes += 1
                self._successes += bool(info.get("valid", False))
        self._steps += len(infos)
        if self.advance is not None:
            self.advance(len(infos), success=f"{self._last_success:.2f}")
        if self.num_timesteps >= self._next_validation:
            self._validate()
            self._next_validation += self.validate_every
        if self.checkpoint_dir is not None and self.num_timesteps >= self._next_checkpoint:
            self._checkpoint()
            self._next_checkpoint += self.checkpoint_every
        return True

    def _checkpoint(self) -> None:
        variant = "scost" if self.social else "noscost"
        self.checkpoint_dir.mkdir(parents=True, exist_ok=True)
        target = self.checkpoint_dir / f"{variant}_step{self.num_timesteps:07d}.zip"
        save_policy(self.model, target, self.config.info(self.social, int(self.num_timesteps)))
        # Rolling: keep the two latest of this variant.
        for old in sorted(self.checkpoint_dir.glob(f"{variant}_step*.zip"))[:-2]:
            old.unlink()

    def _on_rollout_end(self) -> None:
        rewards = [ep["r"] for ep in self.model.ep_info_buffer]
        lengths = [ep["l"] for ep in self.model.ep_info_buffer]
        elapsed = time.perf_counter() - self._t0
        self.rows.append(
            {
                "timesteps": int(self.num_timesteps),
                "kind": "rollout",
                "episode_reward": float(np.mean(rewards)) if rewards else float("nan"),
                "episode_length": float(np.mean(lengths)) if lengths else float("nan"),
                "train_success": self._successes / max(self._episodes, 1),
                "refused_share": self._refused / max(self._steps, 1),
                "steps_per_s": self.num_timesteps / max(elapsed, 1e-9),
                "wall_s": elapsed,
            }
        )
        self._refused = self._steps = self._episodes = self._successes = 0


@dataclass(frozen=True, eq=False)
class TrainedPolicy:
    """The result of :func:`train_policy`.

    Attributes:
        model: The SB3 model (PPO or MaskablePPO).
        curve: One row per rollout and per validation (see the module docstring).
        info: What the policy file records.
        wall_s: Training wall time [s].
    """

    model: BaseAlgorithm
    curve: pd.DataFrame
    info: PolicyInfo
    wall_s: float


def save_policy(model: BaseAlgorithm, path: Path, info: PolicyInfo) -> None:
    """SB3's zip plus the configuration entry, written atomically."""
    with atomic_path(path) as tmp:
        # The temporary name has a suffix (.tmp), so SB3 writes to it as given.
        model.save(tmp)
        add_policy_info(tmp, info)


def _make_env(
    bank: SituationBank, config: PolicyConfig, social: bool, indices: np.ndarray
) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        env = gym.make(
            "namo/StockRegion-v0",
            max_episode_steps=config.max_steps,
            bank=bank,
            social=social,
            step_px=config.step_px,
            window_px=config.window_px,
            max_steps=config.max_steps,
            indices=indices,
            mask_revisits=config.mask_revisits,
            terminal_social_weight=config.terminal_social_weight(social),
        )
        return Monitor(env, info_keywords=("valid",))

    return make


def train_policy(
    config: PolicyConfig,
    social: bool,
    bank: SituationBank,
    params: Params,
    total_steps: int,
    seed: int,
    bank_steps: np.ndarray | None = None,
    validation: tuple[SituationBank, np.ndarray] | None = None,
    checkpoint_dir: Path | None = None,
    advance: Callable[..., None] | None = None,
) -> TrainedPolicy:
    """Train one policy (one configuration, one reward variant).

    Args:
        config: The configuration.
        social: Reward with the social cost (``w scost``).
        bank: Training situations.
        params: ``train_stock`` hyper-parameters.
        total_steps: Environment steps.
        seed: Seeds PPO, torch and the environments.
        bank_steps: :func:`steps_to_valid` of ``bank`` for this configuration (needed
            when the configuration trains on feasible situations only).
        validation: ``(bank, indices)`` of validation situations for the curve.
        checkpoint_dir: Where rolling checkpoints go; none when ``None``.
        advance: Progress callback, called with the number of new steps.

    Returns:
        The model, its curve, its file record and the wall time.

    Raises:
        ValueError: The configuration wants feasible situations and none is.
    """
    tp = params.train_stock
    indices = np.arange(len(bank))
    if config.section.feasible_only:
        if bank_steps is None:
            bank_steps = steps_to_valid(bank, config)
        indices = np.flatnonzero(bank_steps >= 0)
        if indices.size == 0:
            raise ValueError("no training situation admits a valid pose within N moves")
    threads = torch.get_num_threads()
    torch.set_num_threads(tp.torch_threads)
    try:
        factories = [_make_env(bank, config, social, indices) for _ in range(tp.n_envs)]
        vec = SubprocVecEnv(factories) if tp.vec_env == "subproc" else DummyVecEnv(factories)
        algo = MaskablePPO if config.masked else PPO
        policy_cls = MaskableTwoRatePolicy if config.masked else TwoRatePolicy
        sec = config.section
        model = algo(
            policy_cls,
            vec,
            learning_rate=sec.actor_lr,
            n_steps=tp.n_steps,
            batch_size=tp.batch_size,
            n_epochs=tp.n_epochs,
            gamma=tp.gamma,
            gae_lambda=tp.gae_lambda,
            clip_range=tp.clip_range,
            ent_coef=tp.ent_coef,
            policy_kwargs=policy_kwargs(
                sec.encoder,
                sec.features_dim,
                sec.share_features_extractor,
                sec.critic_lr / sec.actor_lr,
            ),
            seed=seed,
            device="cpu",
            verbose=0,
        )
        callback = _CurveCallback(
            config,
            validation,
            tp.validate_every_steps,
            checkpoint_dir,
            tp.checkpoint_every_steps,
            social,
            advance,
        )
        t0 = time.perf_counter()
        model.learn(total_timesteps=total_steps, callback=callback)
        wall = time.perf_counter() - t0
        callback._validate()
        vec.close()
    finally:
        torch.set_num_threads(threads)
    curve = pd.DataFrame(callback.rows)
    curve.insert(0, "config", config.name)
    curve.insert(1, "variant", "scost" if social else "noscost")
    return TrainedPolicy(model, curve, config.info(social, int(model.num_timesteps)), wall)
