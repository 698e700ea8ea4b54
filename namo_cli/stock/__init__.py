"""Stock-region proposal (III-B): situations, the RL environment, the proposers.

Importing the package registers the gymnasium environment ``namo/StockRegion-v0``
(``max_episode_steps`` = N = 30). :func:`make_proposer` builds the proposer the
strategies use from ``stock.proposer``: ``search``, ``sampling`` or ``rl`` (the trained
policy of ``stock.rl_config``, from ``<root>/stock/<config>/policy_{scost,noscost}.zip``).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import gymnasium as gym

if TYPE_CHECKING:
    from namo_cli.params import Params
    from namo_cli.stock.proposers import StockProposer

ENV_ID = "namo/StockRegion-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="namo_cli.stock.env:StockRegionEnv", max_episode_steps=30)

#: The decision itself as an env (:mod:`namo_cli.experiments.decision_env`); registered
#: here, where gymnasium is imported anyway, by its entry-point string (no import upward).
DECISION_ENV_ID = "namo/Decision-v0"

if DECISION_ENV_ID not in gym.registry:
    gym.register(
        id=DECISION_ENV_ID,
        entry_point="namo_cli.experiments.decision_env:DecisionEnv",
        nondeterministic=True,  # rewards include wall-clock planning time
    )


def make_proposer(params: Params, root: Path, social: bool | None = None) -> StockProposer:
    """The proposer ``stock.proposer`` names, with or without social cost.

    Args:
        params: ``stock`` parameters (proposer, social, windows, weights, rl_config).
        root: Artifacts root (the ``rl`` policy is read from ``<root>/stock/``).
        social: Overrides ``stock.social`` when given.

    Returns:
        The proposer.

    Raises:
        MissingArtifactError: ``rl`` and the policy file is missing (run train-stock).
    """
    from namo_cli.stock.proposers import SamplingProposer, SearchProposer

    st = params.stock
    use_social = st.social if social is None else social
    weight = st.social_weight_m if use_social else 0.0
    if st.proposer == "search":
        return SearchProposer(window_px=st.search_window_px, social_weight_m=weight)
    if st.proposer == "sampling":
        return SamplingProposer(
            n_samples=st.sampling_n,
            window_px=st.search_window_px,
            social_weight_m=weight,
            seed=params.seed,
        )
    from namo_cli.stock.rl import load_rl_proposer, policy_path

    return load_rl_proposer(policy_path(root, st.rl_config, use_social))
