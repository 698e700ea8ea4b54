"""A removal's task plan is solved once per symbolic problem: the cached answer is the
planner's, for plans and for the reasons none exists."""

from __future__ import annotations

from namo_cli.belief import PlanningCache
from namo_cli.removal.types import task_plan_tail
from namo_cli.timing import PlanningClock


def test_the_cached_task_plan_is_the_planners_answer() -> None:
    cache = PlanningCache(max_items=8)
    for reachable, pulled in [(True, True), (True, False), (False, False), (True, True)]:
        plain = task_plan_tail("box1", reachable, pulled, PlanningClock())
        clock = PlanningClock()
        cached = task_plan_tail("box1", reachable, pulled, clock, cache)
        if isinstance(plain, str):
            assert cached == plain
        else:
            assert cached.pddl == plain.pddl and cached.steps == plain.steps
        assert clock.components["task_plan"] > 0.0  # a lookup is timed too
    assert len(cache) == 3
    assert (
        task_plan_tail("box2", True, True, PlanningClock(), cache).pddl[0].endswith("box2-grasp)")
    )
