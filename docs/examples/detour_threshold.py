"""A strategy written outside the package: remove a box only when the detour is long.

``DetourThreshold`` bypasses when the detour is at most ``ratio`` times the path the
box blocks, and removes otherwise (falling back to the detour when no stock pose
exists). It uses nothing but the documented strategy API: a ``name`` and
``decide(detection, ctx) -> Decision``, with the helpers of ``namo_cli.strategies``
for the detour and the stock pose (both timed as planning).

Run it beside the paper's strategies (this folder on ``PYTHONPATH``)::

    PYTHONPATH=docs/examples namo benchmark --envs e,b --n 5 \\
        --strategies bypass,removal,detour_threshold:DetourThreshold
"""

from __future__ import annotations

from dataclasses import dataclass

from namo_cli.decision import Decision, Detection, bypass_time_s
from namo_cli.strategies import StrategyContext, bypass_decision, plan_detour, propose_stock


@dataclass(frozen=True)
class DetourThreshold:
    """Bypass when the detour is at most ``ratio`` x the blocked path, else remove."""

    ratio: float = 1.5
    name: str = "detour_threshold"

    def decide(self, detection: Detection, ctx: StrategyContext) -> Decision:
        detour = plan_detour(detection, ctx)
        if detour is not None and detour.length_m <= self.ratio * detection.path.length_m:
            return Decision(
                "bypass",
                f"detour within {self.ratio}x",
                bypass_time_s=bypass_time_s(detour, ctx.speed_mps),
                detour=detour,
            )
        stock = propose_stock(detection, ctx)
        if stock is not None:
            return Decision("remove", f"detour over {self.ratio}x", stock=stock)
        return bypass_decision(detour, ctx.speed_mps, "no stock pose")
