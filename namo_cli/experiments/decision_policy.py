"""A trained ``namo/Decision-v0`` policy as a strategy: bypass or remove, as it learned.

:class:`DecisionPolicyStrategy` plans the detour and the stock pose, builds the
observation the policy was trained on (:func:`~namo_cli.experiments.decision_env.
decision_observation`), takes the actor's most probable action and falls back to the
other option when the chosen one does not exist, exactly as the env does
(:func:`~namo_cli.experiments.decision_env.action_decision`). The forward pass is
timed as ``cost_estimation`` planning (~0.1 ms on one torch thread).

A policy file is SB3's PPO zip with one more entry, ``namo_decision_policy.json``
(:class:`DecisionPolicyInfo`: the network's layout and the observation it reads).
Loading reads only that JSON and the ``policy.pth`` tensors
(``torch.load(weights_only=True)``): no pickled code runs, unlike ``PPO.load``. The
default file is ``<artifacts>/decision/policy.zip`` (:func:`decision_policy_path`), which
:meth:`DecisionPolicyStrategy.from_params` loads, so the strategy runs in the benchmark as
``namo_cli.experiments.decision_policy:DecisionPolicyStrategy``.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from namo_cli.cost.training import torch_threads
from namo_cli.decision import Decision, Detection
from namo_cli.errors import MissingArtifactError
from namo_cli.experiments.decision_env import (
    OBSERVATION_SCALARS,
    action_decision,
    decision_observation,
    observation_size,
    plan_options,
)
from namo_cli.strategies import StrategyContext

if TYPE_CHECKING:
    from namo_cli.cost.estimator import CostEstimator
    from namo_cli.params import Params

#: Name of the configuration entry added to SB3's policy zip.
POLICY_JSON = "namo_decision_policy.json"
#: What makes the policy file (named in the missing-artifact message).
TRAIN_STAGE = "train-decision"
#: Activation functions SB3's ``MlpPolicy`` may be trained with, by name.
ACTIVATIONS: dict[str, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU}


def decision_policy_path(root: Path) -> Path:
    """``<root>/decision/policy.zip``: where the trained decision policy lives."""
    return Path(root) / "decision" / "policy.zip"


@dataclass(frozen=True)
class DecisionPolicyInfo:
    """What a trained decision policy needs at use, stored beside its weights.

    Attributes:
        net_arch: Hidden layer widths of the actor (SB3's ``net_arch["pi"]``).
        activation: ``tanh`` or ``relu``.
        mask_px: Mask side [px] of the observation (0: no masks).
        mask_resolution_m: Mask cell side [m/px].
        scalars: Names of the observation's scalars, in order (the layout check).
        uses_estimator: Trained with a removal-time estimator's c_hat in the observation.
        tier: The tier it was trained on.
        scenes: The training scenes.
        steps_trained: Environment steps (decisions) of training.
    """

    net_arch: tuple[int, ...]
    activation: str
    mask_px: int
    mask_resolution_m: float
    scalars: tuple[str, ...]
    uses_estimator: bool = False
    tier: str = "simple"
    scenes: tuple[str, ...] = ()
    steps_trained: int = 0

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> DecisionPolicyInfo:
        """Inverse of :meth:`to_json` (lists back to tuples)."""
        fields = dict(data)
        for key in ("net_arch", "scalars", "scenes"):
            fields[key] = tuple(fields.get(key, ()))
        return cls(**fields)

    def to_json(self) -> str:
        """The JSON entry of the policy zip."""
        return json.dumps(asdict(self), indent=2, sort_keys=True)


def add_policy_info(path: Path, info: DecisionPolicyInfo) -> None:
    """Append the configuration entry to an SB3 zip."""
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr(POLICY_JSON, info.to_json())


class DecisionActor(nn.Module):
    """The actor of SB3's ``MlpPolicy``: hidden layers, then the 2-way action head.

    Its parameter names are SB3's (``policy_net.*`` of ``mlp_extractor``,
    ``action_net.*``), so the trained state dict loads as it is.
    """

    def __init__(self, n_inputs: int, net_arch: tuple[int, ...], activation: str) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = n_inputs
        for hidden in net_arch:
            layers += [nn.Linear(width, hidden), ACTIVATIONS[activation]()]
            width = hidden
        self.policy_net = nn.Sequential(*layers)
        self.action_net = nn.Linear(width, 2)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        """``(B, n_inputs)`` observations -> ``(B, 2)`` action logits."""
        return self.action_net(self.policy_net(observations))


def _read_policy(path: Path) -> tuple[DecisionPolicyInfo, dict[str, torch.Tensor]]:
    try:
        with zipfile.ZipFile(path) as archive:
            info = DecisionPolicyInfo.from_json(json.loads(archive.read(POLICY_JSON)))
            weights = torch.load(
                io.BytesIO(archive.read("policy.pth")), map_location="cpu", weights_only=True
            )
    except (KeyError, zipfile.BadZipFile, json.JSONDecodeError, TypeError) as exc:
        raise MissingArtifactError(
            str(path), TRAIN_STAGE, f"unreadable ({type(exc).__name__})"
        ) from exc
    return info, weights


def load_decision_actor(path: Path) -> tuple[DecisionActor, DecisionPolicyInfo]:
    """The actor of a policy file, weights only (no pickled code), in eval mode.

    Raises:
        MissingArtifactError: The file is missing, not a decision policy, or made for
            another observation layout (retrain it).
    """
    path = Path(path)
    if not path.is_file():
        raise MissingArtifactError(str(path), TRAIN_STAGE)
    info, weights = _read_policy(path)
    if info.scalars != tuple(name for name, _, _ in OBSERVATION_SCALARS):
        raise MissingArtifactError(str(path), TRAIN_STAGE, "for another observation layout")
    if info.activation not in ACTIVATIONS:
        raise MissingArtifactError(str(path), TRAIN_STAGE, f"of activation '{info.activation}'")
    actor = DecisionActor(observation_size(info.mask_px), info.net_arch, info.activation)
    prefix = "mlp_extractor."
    state = {
        k[len(prefix) :]: v for k, v in weights.items() if k.startswith(prefix + "policy_net.")
    }
    state.update({k: v for k, v in weights.items() if k.startswith("action_net.")})
    try:
        actor.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise MissingArtifactError(str(path), TRAIN_STAGE, "inconsistent with its layout") from exc
    return actor.eval(), info


@dataclass(frozen=True, eq=False)
class DecisionPolicyStrategy:
    """Decides with a trained ``namo/Decision-v0`` policy (greedy action).

    Attributes:
        actor: The policy's actor, in eval mode.
        info: Its configuration (observation layout).
        estimator: The removal-time estimator, when the policy was trained with one.
        name: The strategy's name in records and tables.
    """

    actor: DecisionActor
    info: DecisionPolicyInfo
    estimator: CostEstimator | None = None
    name: str = "decision_ppo"

    @classmethod
    def load(cls, path: Path, estimator: CostEstimator | None = None) -> DecisionPolicyStrategy:
        """The strategy of a policy file.

        Raises:
            MissingArtifactError: Unreadable file, or a policy trained with an estimator
                loaded without one.
        """
        actor, info = load_decision_actor(path)
        if info.uses_estimator and estimator is None:
            raise MissingArtifactError(
                str(path), TRAIN_STAGE, "trained with a removal-time estimator (give one)"
            )
        return cls(actor, info, estimator if info.uses_estimator else None)

    @classmethod
    def from_params(cls, params: Params, root: Path, tier: str) -> DecisionPolicyStrategy:
        """The plug-in hook: ``<root>/decision/policy.zip`` (with the tier's cost network
        when the policy was trained with one)."""
        del params
        path = decision_policy_path(root)
        actor, info = load_decision_actor(path)
        if not info.uses_estimator:
            return cls(actor, info)
        from namo_cli.artifacts import ArtifactPaths
        from namo_cli.cost.estimator import load_cost_estimator
        from namo_cli.platforms.tiers import tier_spec

        suffix = tier_spec(tier).file_suffix
        return cls(actor, info, load_cost_estimator(ArtifactPaths(root).cost_net(suffix)))

    def action(self, observation: np.ndarray) -> int:
        """The greedy action (0 bypass, 1 remove) for one observation."""
        x = torch.from_numpy(np.asarray(observation, dtype=np.float32)).reshape(1, -1)
        with torch_threads(1), torch.inference_mode():
            return int(torch.argmax(self.actor(x)[0]))

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        options = plan_options(detection, ctx)
        obs = decision_observation(
            detection,
            ctx,
            options,
            self.info.mask_px,
            self.info.mask_resolution_m,
            self.estimator,
        )
        with ctx.clock.measure("cost_estimation"):
            action = self.action(obs)
        return action_decision(action, options, ctx.speed_mps)
