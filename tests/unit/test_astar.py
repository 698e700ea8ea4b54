"""A* on the 8-connected grid against the plain Dijkstra reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from namo_cli.geometry.astar import path_length_m, shortest_path, shortest_path_reference


def _check_valid(free: np.ndarray, cells: np.ndarray, start, goal) -> None:
    assert tuple(cells[0]) == tuple(start) and tuple(cells[-1]) == tuple(goal)
    assert free[cells[:, 0], cells[:, 1]].all()
    steps = np.diff(cells, axis=0)
    assert (np.abs(steps).max(axis=1) == 1).all()
    for (r, c), (dr, dc) in zip(cells[:-1], steps, strict=True):
        if dr and dc:  # a diagonal passes between two free cells only
            assert free[r + dr, c] and free[r, c + dc]


def test_matches_reference_on_random_grids() -> None:
    rng = np.random.default_rng(42)
    solved = 0
    for _ in range(120):
        h, w = rng.integers(4, 16, size=2)
        free = rng.random((h, w)) > rng.uniform(0.0, 0.45)
        start = (int(rng.integers(h)), int(rng.integers(w)))
        goal = (int(rng.integers(h)), int(rng.integers(w)))
        fast = shortest_path(free, start, goal, 0.1)
        ref = shortest_path_reference(free, start, goal, 0.1)
        assert (fast is None) == (ref is None)
        if fast is None:
            continue
        solved += 1
        assert fast.length_m == pytest.approx(ref.length_m, abs=1e-9)
        _check_valid(free, fast.cells, start, goal)
        assert path_length_m(fast.cells, 0.1) == pytest.approx(fast.length_m)
    assert solved > 40  # the sample is not all trivially blocked


def test_open_grid_length_is_octile() -> None:
    free = np.ones((30, 40), dtype=bool)
    path = shortest_path(free, (0, 0), (20, 35), 0.025)
    assert path is not None
    assert path.length_m == pytest.approx((15 + 20 * math.sqrt(2)) * 0.025)


def test_start_equals_goal() -> None:
    free = np.ones((5, 5), dtype=bool)
    path = shortest_path(free, (2, 2), (2, 2), 0.1)
    assert path is not None and path.length_m == 0.0 and path.cells.tolist() == [[2, 2]]


def test_none_when_blocked_off_grid_or_unreachable() -> None:
    free = np.ones((10, 10), dtype=bool)
    free[:, 5] = False
    assert shortest_path(free, (0, 0), (9, 9), 0.1) is None
    assert shortest_path(free, (0, 5), (0, 0), 0.1) is None  # start in an obstacle
    assert shortest_path(free, (0, 0), (0, 5), 0.1) is None  # goal in an obstacle
    assert shortest_path(free, (0, 0), (10, 0), 0.1) is None  # goal off the grid
    assert shortest_path(free, (-1, 0), (0, 0), 0.1) is None


def test_no_corner_cutting() -> None:
    # Two obstacle cells touch diagonally; the diagonal gap between them is closed.
    free = np.ones((2, 2), dtype=bool)
    free[0, 1] = False
    free[1, 0] = False
    assert shortest_path(free, (0, 0), (1, 1), 0.1) is None
    # With one corner obstacle the path goes around it: 2 straight steps, not a diagonal.
    free = np.ones((3, 3), dtype=bool)
    free[0, 1] = False
    path = shortest_path(free, (0, 0), (1, 1), 0.1)
    assert path is not None
    assert path.length_m == pytest.approx(0.2)


def test_rejects_non_2d() -> None:
    with pytest.raises(ValueError):
        shortest_path(np.ones(5, dtype=bool), (0, 0), (0, 1), 0.1)


def test_the_flood_fill_says_what_the_search_finds() -> None:
    """``shortest_path`` answers "no path" by a 4-connected flood fill before searching:
    it must agree with the search itself, diagonal squeezes included."""
    from namo_cli.geometry.astar import _MOVES, _astar_kernel, _connected

    rng = np.random.default_rng(8)
    disagree = unreachable = 0
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(3, 14, size=2))
        free = rng.random((h, w)) > rng.uniform(0.2, 0.6)
        sr, sc, gr, gc = (int(rng.integers(n)) for n in (h, w, h, w))
        if not (free[sr, sc] and free[gr, gc]):
            continue
        cost, _ = _astar_kernel(free, sr, sc, gr, gc, _MOVES, 10**9)
        disagree += _connected(free, sr, sc, gr, gc) != np.isfinite(cost)
        unreachable += not np.isfinite(cost)
    assert disagree == 0
    assert unreachable > 20


@pytest.mark.parametrize("gap", [True, False])
def test_a_long_search_gives_the_reference_answer_past_its_connectivity_check(gap: bool) -> None:
    """A search longer than the flood-fill check point: the same path length as the
    reference when the wall has a gap, None when it has none."""
    from namo_cli.geometry.astar import _CONNECTIVITY_CHECK_AFTER

    rng = np.random.default_rng(5)
    free = rng.random((220, 220)) > 0.15
    free[:, 110] = False
    if gap:
        free[200:203, 110] = True
    start, goal = (5, 5), (5, 215)
    free[start] = free[goal] = True
    assert free.sum() > 2 * _CONNECTIVITY_CHECK_AFTER
    fast = shortest_path(free, start, goal, 0.1)
    ref = shortest_path_reference(free, start, goal, 0.1)
    assert (fast is None) == (ref is None) == (not gap)
    if gap:
        assert fast.length_m == pytest.approx(ref.length_m, abs=1e-9)
        _check_valid(free, fast.cells, start, goal)
