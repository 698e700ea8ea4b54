"""How many draws a benchmark runs per scene when --n is not given."""

from __future__ import annotations

from stages.benchmark import draws_per_scene


def test_a_family_set_is_one_draw_per_layout() -> None:
    assert draws_per_scene(["borderline"], 100) == 1
    assert draws_per_scene(["corridor_alcove", "a"], 100) == 1


def test_named_scenes_take_the_tables_default() -> None:
    assert draws_per_scene(["a", "b"], 100) == 100
    assert draws_per_scene(["borderline_007"], 30) == 30
