"""The oracle strategy (beyond the paper): try both options, keep the faster.

At each detection the oracle saves the simulation, executes the bypass to the end of
the episode, restores, executes the removal to the end, and keeps the run that reached
the goal in less simulated time (planning, wall clock, is left out of the ranking so
that the bound is reproducible; it is in the kept run's total),
recursively for later detections: it searches the sequence of decisions, bypass or
remove at each box met. Its total time is the bound the others are measured against
(regret = total / oracle total); it knows the future no strategy can know. Only the
chosen branch's planning is charged.

Cost. Searching every sequence takes ``2^k`` runs for ``k`` boxes met, which a building
with dozens of movables cannot afford. ``max_depth`` bounds the search: below that
many decisions each branch is finished twice, by priority removal and by detour-first
(:class:`~namo_cli.strategies.DetourFirstStrategy`), the better kept: at most
``2^(max_depth + 1)`` runs. The bound then covers every sequence that is free for its
first ``max_depth`` decisions and follows either policy after them; in particular it is
never slower than priority removal, detour-first or priority bypass on the same draw.
With ``k <= max_depth`` (every scene of Tables II and III) the search is exhaustive.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from namo_cli.decision import Decision, Detection, bypass_time_s
from namo_cli.failures import Failure
from namo_cli.strategies import (
    DetourFirstStrategy,
    RemovalStrategy,
    Strategy,
    plan_detour,
    propose_stock,
)

if TYPE_CHECKING:
    from namo_cli.episode import EpisodeRecord, EpisodeRunner


def _total(record: EpisodeRecord) -> float:
    return record.total_s if record.success else math.inf


def _rank(record: EpisodeRecord) -> float:
    # Branches are ranked by simulated time: their planning is wall clock (under 1 % of
    # the total here), and ranking on it would make the bound depend on machine load.
    return record.execution_s if record.success else math.inf


#: What finishes a branch at the depth limit (the better of the two is kept).
CONTINUATIONS: tuple[Strategy, ...] = (RemovalStrategy(), DetourFirstStrategy())


@dataclass(frozen=True)
class OracleStrategy:
    """Executes both options of every decision in copies of the world; keeps the faster.

    Attributes:
        max_depth: Decisions searched both ways; later ones are finished by each of
            :data:`CONTINUATIONS`. None: every decision (``2^k`` runs).
    """

    name: str = "oracle"
    max_depth: int | None = None

    def decide(self, detection: Detection, ctx: object) -> Decision:  # pragma: no cover
        raise TypeError("the oracle drives the episode itself: use run_episode, which calls play")

    def play(self, runner: EpisodeRunner, depth: int = 0) -> EpisodeRecord:
        """Play the episode from the runner's current state; return the best record.

        Args:
            runner: The episode, at its current state.
            depth: Decisions already searched above this one.
        """
        detection = runner.advance()
        if detection is None:
            return runner.record
        if self.max_depth is not None and depth >= self.max_depth:
            return _finish_with_continuations(runner, detection)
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
            # A dead end may take back earlier bypasses; the episode then goes on.
            return self.play(runner, depth)
        index = len(runner.record.decisions)

        def branch(option: Decision) -> Callable[[], EpisodeRecord]:
            def play() -> EpisodeRecord:
                runner.apply(detection, option)
                return self.play(runner, depth + 1)

            return play

        best, _, totals, executions = _best_branch(
            runner, [(option.action, branch(option)) for option in options]
        )
        entry = best.decisions[index]
        entry["reason"] = "oracle: faster in simulation"
        entry["oracle_totals_s"] = totals
        entry["oracle_execution_s"] = executions
        return best


def _best_branch(
    runner: EpisodeRunner, branches: list[tuple[str, Callable[[], EpisodeRecord]]]
) -> tuple[EpisodeRecord, str, dict[str, float], dict[str, float]]:
    """Play each branch from the runner's current state (saved once, restored before each);
    return the fastest record, its branch's name, and every branch's total and rank [s]."""
    snap = runner.snapshot()
    best: EpisodeRecord | None = None
    best_name = ""
    totals: dict[str, float] = {}
    executions: dict[str, float] = {}
    for name, play in branches:
        runner.restore(snap)
        record = play()
        totals[name] = _total(record)
        executions[name] = _rank(record)
        if best is None or _rank(record) < _rank(best):
            best, best_name = record, name
    runner.discard(snap)
    assert best is not None
    return best, best_name, totals, executions


def _finish_with_continuations(runner: EpisodeRunner, detection: Detection) -> EpisodeRecord:
    """Finish the episode from ``detection`` with each continuation; keep the faster."""
    index = len(runner.record.decisions)

    def finish(strategy: Strategy) -> Callable[[], EpisodeRecord]:
        def play() -> EpisodeRecord:
            runner.apply(detection, strategy.decide(detection, runner.context))
            return runner.run(strategy)

        return play

    best, best_name, totals, _ = _best_branch(
        runner, [(strategy.name, finish(strategy)) for strategy in CONTINUATIONS]
    )
    if index < len(best.decisions):
        entry = best.decisions[index]
        entry["reason"] = f"oracle depth limit: finished by {best_name} ({entry['reason']})"
        entry["oracle_continuation_totals_s"] = totals
    return best
