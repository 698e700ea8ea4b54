"""The RL stock-region proposer (III-B): the trained policy rolled out at most N steps.

"The stock region is proposed by applying the learned policy a maximum of N times
starting from the observed situation and stopping when all the constraints are met."
The rollout runs on the environment's own :class:`LocalSituation`, so use and training
share one set of dynamics, and calls the actor (encoder + action head) directly under
``torch.inference_mode()``: SB3's ``predict`` costs ~1 ms a step in wrappers alone.
Actions are the argmax of the logits (deterministic); a ``maskable_ppo`` policy never
picks a refused move, a ``ppo`` one (the paper's) may, and then stays where it is.

A policy file is SB3's zip with one more entry, ``namo_policy.json`` (the configuration).
Loading reads only that JSON and the ``policy.pth`` tensors
(``torch.load(weights_only=True)``): no pickled code runs, unlike ``PPO.load``.

With an acceptance test (:mod:`namo_cli.stock.way_open`), the policy's final pose is
tested once; when it is rejected, the proposal is the search proposer's answer under the
same test (:attr:`RLProposer.fallback`, with the checks left of its budget: at most
``max_checks`` in all), marked ``fallback=True`` so that records can count how often the
policy's pose closed the way. A rollout that reaches no valid pose
still gives ``None`` (the test never turns a missing pose into one).
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from namo_cli.errors import MissingArtifactError
from namo_cli.stock.env import MOVES, LocalSituation
from namo_cli.stock.policy import ActorNetwork, actor_network
from namo_cli.stock.proposers import SearchProposer, StockProposal
from namo_cli.stock.situation import StockSituation
from namo_cli.stock.way_open import Acceptance

#: Name of the configuration entry added to SB3's policy zip.
POLICY_JSON = "namo_policy.json"
#: The stage that makes the policy files.
TRAIN_STAGE = "train-stock"


def policy_path(root: Path, config: str, social: bool) -> Path:
    """``<root>/stock/<config>/policy_scost.zip`` (or ``policy_noscost.zip``)."""
    return Path(root) / "stock" / config / ("policy_scost.zip" if social else "policy_noscost.zip")


@dataclass(frozen=True)
class PolicyInfo:
    """What a trained policy needs at use, stored beside its weights.

    Attributes:
        config: ``paper`` or ``improved``.
        social: Trained with the social cost (``w scost``).
        encoder: Encoder name (see :data:`policy.EXTRACTORS`).
        features_dim: Width of the encoder's output.
        masked: Refused moves are masked (``maskable_ppo``), in training and at use.
        mask_revisits: Moves back to a visited pose are masked too.
        step_px: One move [px].
        max_steps: ``N``.
        window_px: Observation side [px].
        steps_trained: Environment steps of training.
        terminal_social_weight: Weight of the final pose's social cost in the success
            reward it was trained with (0: eq. 1 as printed, or ``w/o scost``).
    """

    config: str
    social: bool
    encoder: str
    features_dim: int
    masked: bool
    step_px: int
    max_steps: int
    window_px: int
    steps_trained: int = 0
    mask_revisits: bool = False
    terminal_social_weight: float = 0.0


def add_policy_info(path: Path, info: PolicyInfo) -> None:
    """Append the configuration entry to an SB3 zip."""
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr(POLICY_JSON, json.dumps(asdict(info), indent=2, sort_keys=True))


def rollout(
    actor: ActorNetwork, local: LocalSituation, masked: bool, mask_revisits: bool = False
) -> tuple[tuple[int, int] | None, int]:
    """Roll the policy out from the box pose, at most ``N`` steps.

    Args:
        actor: Encoder + action head.
        local: The cropped situation (its ``max_steps`` is N).
        masked: Never pick a refused move.
        mask_revisits: Nor a move back to a visited pose, while another is possible.

    Returns:
        ``(lattice offset of the valid pose, steps)``, or ``(None, N)`` when none was
        reached.
    """
    a, b = 0, 0
    if local.is_valid(0, 0):
        return (0, 0), 0
    visited = {(0, 0)} if mask_revisits else None
    with torch.inference_mode():
        for t in range(1, local.max_steps + 1):
            obs = torch.from_numpy(local.observation(a, b)).unsqueeze(0)
            logits = actor(obs)[0]
            if masked:
                mask = torch.from_numpy(local.action_mask(a, b, visited))
                logits = logits.masked_fill(~mask, -torch.inf)
            move = MOVES[int(torch.argmax(logits))]
            na, nb = a + int(move[0]), b + int(move[1])
            if local.is_clear(na, nb):
                a, b = na, nb
                if visited is not None:
                    visited.add((a, b))
                if local.is_valid(a, b):
                    return (a, b), t
    return None, local.max_steps


@dataclass(frozen=True, eq=False)
class RLProposer:
    """The trained policy as a :class:`StockProposer`.

    Attributes:
        actor: Encoder + action head, in eval mode.
        info: The policy's configuration.
        skip_unreachable: Return ``None`` at once when an exact breadth-first search
            (0.04 ms) shows no valid pose within N moves: the rollout could not reach
            one, so the outcome is the same, N forward passes (~0.25 ms each) sooner.
        fallback: The proposer asked, under the same acceptance test, when the test
            rejects the policy's pose (its window and social weight should match the
            ``search`` baseline's: ``stock.search_window_px``, ``stock.social_weight_m``
            when the policy is ``w scost``).
    """

    actor: ActorNetwork
    info: PolicyInfo
    skip_unreachable: bool = True
    fallback: SearchProposer = field(default_factory=SearchProposer)

    @property
    def name(self) -> str:
        return "rl_scost" if self.info.social else "rl_noscost"

    def propose(
        self, situation: StockSituation, accept: Acceptance | None = None
    ) -> StockProposal | None:
        local = LocalSituation.from_situation(
            situation, self.info.step_px, self.info.max_steps, self.info.window_px
        )
        if self.skip_unreachable and local.steps_to_valid() is None:
            return None
        offset, steps = rollout(self.actor, local, self.info.masked, self.info.mask_revisits)
        if offset is None:
            return None
        row, col = local.cell(*offset)
        x, y = situation.spec.cell_to_world(row, col)
        if accept is not None and not accept((x, y)):
            # The policy's pose used one check of the budget: the search gets the rest.
            budget = self.fallback.accept_budget
            if budget.max_checks <= 1:
                return None
            search = replace(
                self.fallback, accept_budget=replace(budget, max_checks=budget.max_checks - 1)
            )
            other = search.propose(situation, accept)
            if other is None:
                return None
            return replace(other, steps=steps, checks=1 + other.checks, fallback=True)
        move = float(np.hypot(x - situation.box_pose[0], y - situation.box_pose[1]))
        return StockProposal(
            x, y, move, float(situation.social_cost[row, col]), steps, 0 if accept is None else 1
        )


def _read_policy(path: Path) -> tuple[PolicyInfo, dict[str, Any]]:
    try:
        with zipfile.ZipFile(path) as archive:
            info = PolicyInfo(**json.loads(archive.read(POLICY_JSON)))
            weights = torch.load(
                io.BytesIO(archive.read("policy.pth")), map_location="cpu", weights_only=True
            )
    except (KeyError, zipfile.BadZipFile, json.JSONDecodeError, TypeError) as exc:
        raise MissingArtifactError(
            str(path), TRAIN_STAGE, f"unreadable ({type(exc).__name__})"
        ) from exc
    return info, weights


def load_rl_proposer(path: Path, fallback: SearchProposer | None = None) -> RLProposer:
    """Load a trained policy file as a proposer (weights only, no pickled code).

    Args:
        path: The policy zip.
        fallback: The search proposer used when an acceptance test rejects the policy's
            pose (default: :class:`SearchProposer` with its defaults).

    Raises:
        MissingArtifactError: The file is missing or not a namo policy.
    """
    path = Path(path)
    if not path.is_file():
        raise MissingArtifactError(str(path), TRAIN_STAGE)
    info, weights = _read_policy(path)
    space = gym.spaces.Box(0, 255, (3, info.window_px, info.window_px), np.uint8)
    actor = actor_network(space, info.encoder, info.features_dim)
    prefix = "pi_features_extractor."
    state = {f"encoder.{k[len(prefix) :]}": v for k, v in weights.items() if k.startswith(prefix)}
    state.update({k: v for k, v in weights.items() if k.startswith("action_net.")})
    actor.load_state_dict(state, strict=True)
    actor.eval()
    return RLProposer(actor=actor, info=info, fallback=fallback or SearchProposer())
