"""Why an episode failed: one closed vocabulary for strategies, removals and episodes.

Every failed episode carries one :class:`Failure` (``failure_reason`` in records, tables
and pictures, so that failures group) and a free-text ``failure_detail`` for what went
wrong inside it (the removal's own reason, the follower's). The values are stable
strings: they are columns of ``episodes.parquet``.
"""

from __future__ import annotations

from enum import Enum


class Failure(str, Enum):
    """The reason an episode ended without reaching its goal."""

    NO_PATH_TO_GOAL = "no_path_to_goal"
    """No path to the goal on the static map from the start."""
    NO_DETOUR = "no_detour"
    """A bypass-only strategy met a box with no way round it."""
    NO_DETOUR_NO_STOCK = "no_detour_no_stock"
    """Neither a detour nor a stock pose exists for the box met."""
    REMOVAL_UNPLANNED_NO_DETOUR = "removal_unplanned_no_detour"
    """The decided removal could not be planned, nor a detour found instead."""
    REMOVAL_FAILED = "removal_failed"
    """A removal failed in execution (detail: the executor's reason)."""
    REMOVAL_FAILED_NO_PATH = "removal_failed_no_path"
    """A removal displaced the box and then no path to the goal was left."""
    NO_PATH_AFTER_REMOVAL = "no_path_after_removal"
    """The box was put away but the goal is not reachable from the drop-off."""
    STUCK = "stuck"
    """The robot stopped making progress along its path (and had no re-plan left)."""
    STUCK_NO_PATH = "stuck_no_path"
    """Stuck, and no path to the goal from where it stood."""
    BUDGET = "budget"
    """The episode's simulated-time budget ran out."""
    TOO_MANY_DECISIONS = "too_many_decisions"
    """The strategy kept deciding without reaching the goal."""

    def __str__(self) -> str:
        return self.value


def failure_of_follow(reason: str) -> Failure:
    """The episode failure of a path follower's stop reason (``stuck``, ``budget``)."""
    return Failure.STUCK if reason == "stuck" else Failure.BUDGET
