"""The oracle strategy (beyond the paper): try both options, keep the faster.

At each detection the oracle saves the simulation, executes the bypass to the end of
the episode, restores, executes the removal to the end, and keeps the run that reached
the goal in less simulated time (planning, wall clock, is left out of the ranking so
that the bound is reproducible; it is in the kept run's total),
recursively for later detections (2^k runs for k boxes met). It knows the future no
strategy can know: its total time is the lower bound the others are measured against
(regret = total / oracle total). Only the chosen branch's planning is charged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from namo_cli.decision import Decision, Detection, bypass_time_s
from namo_cli.failures import Failure
from namo_cli.strategies import plan_detour, propose_stock

if TYPE_CHECKING:
    from namo_cli.episode import EpisodeRecord, EpisodeRunner


def _total(record: EpisodeRecord) -> float:
    return record.total_s if record.success else math.inf


def _rank(record: EpisodeRecord) -> float:
    # Branches are ranked by simulated time: their planning is wall clock (under 1 % of
    # the total here), and ranking on it would make the bound depend on machine load.
    return record.execution_s if record.success else math.inf


@dataclass(frozen=True)
class OracleStrategy:
    """Executes both options of every decision in copies of the world; keeps the faster."""

    name: str = "oracle"

    def decide(self, detection: Detection, ctx: object) -> Decision:  # pragma: no cover
        raise TypeError("the oracle drives the episode itself: use run_episode, which calls play")

    def play(self, runner: EpisodeRunner) -> EpisodeRecord:
        """Play the episode from the runner's current state; return the best record."""
        detection = runner.advance()
        if detection is None:
            return runner.record
        ctx = runner.context
        options: list[Decision] = []
        detour = plan_detour(detection, ctx)
        if detour is not None:
            options.append(
                Decision("bypass", "oracle", bypass_time_s(detour, ctx.speed_mps), detour=detour)
            )
        stock = propose_stock(detection, ctx)
        if stock is not None:
            options.append(Decision("remove", "oracle", stock=stock))
        if not options:
            runner.apply(
                detection,
                Decision(
                    "fail",
                    "neither a detour nor a stock region",
                    failure=Failure.NO_DETOUR_NO_STOCK,
                ),
            )
            return runner.record
        index = len(runner.record.decisions)
        snap = runner.snapshot()
        best: EpisodeRecord | None = None
        totals: dict[str, float] = {}
        executions: dict[str, float] = {}
        for option in options:
            runner.restore(snap)
            runner.apply(detection, option)
            record = self.play(runner)
            totals[option.action] = _total(record)
            executions[option.action] = _rank(record)
            if best is None or _rank(record) < _rank(best):
                best = record
        runner.discard(snap)
        assert best is not None
        entry = best.decisions[index]
        entry["reason"] = "oracle: faster in simulation"
        entry["oracle_totals_s"] = totals
        entry["oracle_execution_s"] = executions
        return best
