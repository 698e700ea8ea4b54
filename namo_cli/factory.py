"""Building the configured pieces from parameters and artifacts: proposers, strategies.

Stages and the benchmark ask here for "the strategy called X" or "the proposer that
``stock.proposer`` names"; what needs a trained artifact (the RL policy, the cost
network) is loaded from the artifacts root, and a missing one names the stage that
makes it.

Strategies are plug-ins: besides the paper's (:func:`builtin_strategy_names`), a name may
be ``package.module:Class`` (any importable class with a ``name`` and
``decide(detection, ctx)``; see ``docs/custom_strategy.md``) or a name registered by an
installed package under the ``namo.strategies`` entry-point group. A class with a
``from_params(params, root, tier)`` classmethod is built with it (to load its own
artifacts); any other is built with no arguments.
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from namo_cli.artifacts import ArtifactPaths
from namo_cli.errors import NamoInputError
from namo_cli.oracle import OracleStrategy
from namo_cli.params import Params
from namo_cli.platforms.tiers import tier_spec
from namo_cli.stock.proposers import StockProposer
from namo_cli.strategies import (
    BypassStrategy,
    DetourFirstStrategy,
    OursStrategy,
    RemovalStrategy,
    Strategy,
)
from namo_cli.strategies import strategy_names as builtin_strategy_names

#: The entry-point group under which installed packages register strategies.
ENTRY_POINT_GROUP = "namo.strategies"


def plugin_strategies() -> dict[str, Any]:
    """Strategies that installed packages register (entry-point name -> entry point)."""
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def strategy_names() -> tuple[str, ...]:
    """Every strategy known by name: the paper's, then the registered plug-ins."""
    return (*builtin_strategy_names(), *sorted(plugin_strategies()))


def is_strategy_reference(name: str) -> bool:
    """Whether ``name`` is a ``package.module:Class`` reference to a strategy class."""
    module, sep, attr = name.partition(":")
    return bool(sep and module and attr.isidentifier())


def _plugin(cls: Any, name: str, params: Params, root: Path, tier: str) -> Strategy:
    build = getattr(cls, "from_params", None)
    strategy = build(params, root, tier) if build is not None else cls()
    if not callable(getattr(strategy, "decide", None)) or not isinstance(
        getattr(strategy, "name", None), str
    ):
        raise NamoInputError(f"strategy '{name}' has no name or no decide(detection, ctx)")
    return strategy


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
    if name == "detour_first":
        return DetourFirstStrategy()
    if name == "oracle":
        return OracleStrategy(max_depth=params.benchmark.oracle_max_depth)  # type: ignore[return-value]
    if name == "ours":
        suffix = tier_spec(tier).file_suffix
        paths = ArtifactPaths(root)
        in_view = params.decision.boxes_in_view
        rest_from = params.decision.rest_from
        if params.cost.model == "cnn":
            from namo_cli.cost.estimator import load_cost_estimator

            return OursStrategy(
                load_cost_estimator(paths.cost_net(suffix)),
                boxes_in_view=in_view,
                rest_from=rest_from,
            )
        from namo_cli.cost.feature_estimator import load_feature_estimator

        model = params.cost.model
        estimator = load_feature_estimator(paths.cost_model(model, suffix))
        if estimator.name != model:
            raise NamoInputError(
                f"{paths.cost_model(model, suffix)} holds a {estimator.name} model, not {model}"
            )
        return OursStrategy(estimator, boxes_in_view=in_view, rest_from=rest_from)
    if name in (plugins := plugin_strategies()):
        return _plugin(plugins[name].load(), name, params, root, tier)
    if is_strategy_reference(name):
        module_name, _, attr = name.partition(":")
        try:
            cls = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as exc:
            raise NamoInputError(f"strategy '{name}' cannot be imported: {exc}") from None
        return _plugin(cls, name, params, root, tier)
    raise NamoInputError(
        f"unknown strategy '{name}' (known: {', '.join(strategy_names())}; or a plug-in, "
        "package.module:Class)"
    )
