"""Building the configured pieces from parameters and artifacts: proposers, strategies.

Stages and the benchmark ask here for "the strategy called X" or "the proposer that
``stock.proposer`` names"; what needs a trained artifact (the RL policy, the cost
network) is loaded from the artifacts root, and a missing one names the stage that
makes it.
"""

from __future__ import annotations

from pathlib import Path

from namo_cli.artifacts import ArtifactPaths
from namo_cli.errors import NamoInputError
from namo_cli.oracle import OracleStrategy
from namo_cli.params import Params
from namo_cli.platforms.tiers import tier_spec
from namo_cli.stock.proposers import StockProposer
from namo_cli.strategies import (
    BypassStrategy,
    OursStrategy,
    RemovalStrategy,
    Strategy,
    strategy_names,
)


def make_proposer(params: Params, root: Path) -> StockProposer:
    """The stock-region proposer that ``stock.proposer`` names (w or w/o social cost)."""
    from namo_cli.stock import make_proposer as stock_proposer

    return stock_proposer(params, root)


def make_strategy(name: str, params: Params, root: Path, tier: str = "simple") -> Strategy:
    """A strategy by name; ``ours`` loads the tier's cost network from the artifacts.

    Raises:
        NamoInputError: Unknown strategy (the message lists the known ones), or a missing
            artifact (the message names the stage that makes it).
    """
    if name == "bypass":
        return BypassStrategy()
    if name == "removal":
        return RemovalStrategy()
    if name == "oracle":
        return OracleStrategy()  # type: ignore[return-value]
    if name == "ours":
        from namo_cli.cost.estimator import load_cost_estimator

        suffix = tier_spec(tier).file_suffix
        return OursStrategy(load_cost_estimator(ArtifactPaths(root).cost_net(suffix)))
    raise NamoInputError(f"unknown strategy '{name}' (known: {', '.join(strategy_names())})")
