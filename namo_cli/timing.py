"""Planning time: the wall clock of the planning code, per component (DESIGN.md section 2).

Execution time is simulated time and comes from the world; planning time is measured
here with ``time.perf_counter`` around each piece of planning code, so the episode
record can break it down (global path, stock proposal, cost estimation, task plan,
motion plans).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator

#: The components of planning time an episode record reports.
PLANNING_COMPONENTS: tuple[str, ...] = (
    "global_path",
    "detour",
    "stock_proposal",
    "cost_estimation",
    "task_plan",
    "motion_plan",
)


class PlanningClock:
    """Accumulates wall-clock planning time [s] per component."""

    def __init__(self) -> None:
        self.components: dict[str, float] = dict.fromkeys(PLANNING_COMPONENTS, 0.0)

    @contextlib.contextmanager
    def measure(self, component: str) -> Iterator[None]:
        """Time the enclosed block and add it to ``component``."""
        if component not in self.components:
            raise KeyError(f"unknown planning component '{component}'")
        start = time.perf_counter()
        try:
            yield
        finally:
            self.components[component] += time.perf_counter() - start

    @property
    def total_s(self) -> float:
        """All planning time so far [s]."""
        return float(sum(self.components.values()))
