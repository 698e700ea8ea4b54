"""A* on an 8-connected occupancy grid, octile heuristic, compiled with numba.

Moves go to the 8 neighbours; a straight move costs 1 cell, a diagonal sqrt(2). A
diagonal move is allowed only when both orthogonal cells it passes between are free, so
a path never cuts an obstacle's corner. The octile distance is admissible and consistent
for these costs, so the returned path is a shortest one.

:func:`shortest_path` is the compiled planner; :func:`shortest_path_reference` is a
plain-Python Dijkstra kept for the tests; ``tests/benchmarks`` times both (the numba
one compiles once, cached on disk).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numba
import numpy as np

SQRT2 = math.sqrt(2.0)

# (drow, dcol) of the 8 neighbours; the first four are straight moves.
_MOVES = np.array(
    [[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=np.int64
)


@dataclass(frozen=True)
class GridPath:
    """A path on the grid.

    Attributes:
        cells: ``(N, 2) int`` ``(row, col)`` from start to goal, inclusive.
        length_m: Path length [m] (sum of straight and diagonal steps).
    """

    cells: np.ndarray
    length_m: float


@numba.njit(cache=True)
def heap_push(keys, vals, size, key, val):
    """Push ``(key, val)`` on a binary min-heap stored in ``keys``/``vals``; the new size."""
    i = size
    keys[i] = key
    vals[i] = val
    while i > 0:
        parent = (i - 1) >> 1
        if keys[parent] <= keys[i]:
            break
        keys[parent], keys[i] = keys[i], keys[parent]
        vals[parent], vals[i] = vals[i], vals[parent]
        i = parent
    return size + 1


@numba.njit(cache=True)
def heap_pop(keys, vals, size):
    """Pop the smallest key's value from the heap; ``(value, new size)``."""
    top = vals[0]
    size -= 1
    keys[0] = keys[size]
    vals[0] = vals[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        child = left
        if left + 1 < size and keys[left + 1] < keys[left]:
            child = left + 1
        if keys[i] <= keys[child]:
            break
        keys[child], keys[i] = keys[i], keys[child]
        vals[child], vals[i] = vals[i], vals[child]
        i = child
    return top, size


#: Expansions after which a search checks that a path can exist at all (speed only).
_CONNECTIVITY_CHECK_AFTER = 16384


@numba.njit(cache=True)
def _connected(free, sr, sc, gr, gc):
    """Whether the goal is in the start's 4-connected free component: the cells A*
    reaches, since a diagonal move needs both cells beside it free. A flood fill costs a
    few per cent of a search that must exhaust the component to find no path."""
    h, w = free.shape
    goal = gr * w + gc
    visited = np.zeros(h * w, dtype=np.bool_)
    stack = np.empty(h * w, dtype=np.int64)
    stack[0] = sr * w + sc
    visited[stack[0]] = True
    size = 1
    while size > 0:
        size -= 1
        node = stack[size]
        if node == goal:
            return True
        r = node // w
        c = node - r * w
        for k in range(4):
            nr = r + (1, -1, 0, 0)[k]
            nc = c + (0, 0, 1, -1)[k]
            if nr < 0 or nr >= h or nc < 0 or nc >= w or not free[nr, nc]:
                continue
            nb = nr * w + nc
            if not visited[nb]:
                visited[nb] = True
                stack[size] = nb
                size += 1
    return False


@numba.njit(cache=True)
def _astar_kernel(free, sr, sc, gr, gc, moves, check_after):
    h, w = free.shape
    n = h * w
    # Only reached cells are read: `seen` (zero pages, mapped lazily) stands for
    # g = inf, so a building-sized grid is not filled on every call.
    g = np.empty(n)
    parent = np.empty(n, dtype=np.int64)
    seen = np.zeros(n, dtype=np.bool_)
    closed = np.zeros(n, dtype=np.bool_)
    cap = 8 * n + 1
    keys = np.empty(cap)
    vals = np.empty(cap, dtype=np.int64)
    start = sr * w + sc
    goal = gr * w + gc
    g[start] = 0.0
    seen[start] = True
    size = heap_push(keys, vals, 0, 0.0, start)
    sqrt2 = math.sqrt(2.0)
    expanded = 0
    while size > 0:
        node, size = heap_pop(keys, vals, size)
        if closed[node]:
            continue
        if node == goal:
            break
        closed[node] = True
        expanded += 1
        # A search that finds no path must exhaust the start's component; a long one
        # asks a flood fill (a few per cent of that) once whether the goal is in it.
        if expanded == check_after and not _connected(free, sr, sc, gr, gc):
            return np.inf, parent
        r = node // w
        c = node - r * w
        for k in range(8):
            dr = moves[k, 0]
            dc = moves[k, 1]
            nr = r + dr
            nc = c + dc
            if nr < 0 or nr >= h or nc < 0 or nc >= w or not free[nr, nc]:
                continue
            if k >= 4:
                if not free[r + dr, c] or not free[r, c + dc]:
                    continue
                step = sqrt2
            else:
                step = 1.0
            nb = nr * w + nc
            if closed[nb]:
                continue
            cand = g[node] + step
            if not seen[nb] or cand < g[nb]:
                seen[nb] = True
                g[nb] = cand
                parent[nb] = node
                ar = abs(nr - gr)
                ac = abs(nc - gc)
                heur = max(ar, ac) + (sqrt2 - 1.0) * min(ar, ac)
                size = heap_push(keys, vals, size, cand + heur, nb)
    return (g[goal] if seen[goal] else np.inf), parent


def _unwind(parent: np.ndarray, start: int, goal: int, width: int) -> np.ndarray:
    nodes = [goal]
    while nodes[-1] != start:
        nodes.append(int(parent[nodes[-1]]))
    nodes.reverse()
    idx = np.asarray(nodes, dtype=np.int64)
    return np.stack([idx // width, idx % width], axis=1)


def _check(free: np.ndarray, start_rc: tuple[int, int], goal_rc: tuple[int, int]) -> bool:
    if free.ndim != 2:
        raise ValueError(f"free must be a 2-D grid, got shape {free.shape}")
    h, w = free.shape
    for r, c in (start_rc, goal_rc):
        if not (0 <= r < h and 0 <= c < w) or not free[r, c]:
            return False
    return True


def shortest_path(
    free: np.ndarray,
    start_rc: tuple[int, int],
    goal_rc: tuple[int, int],
    resolution_m: float,
) -> GridPath | None:
    """Shortest 8-connected path between two free cells.

    Args:
        free: ``(H, W) bool``, True where the robot's centre may be (an inflated map's
            complement).
        start_rc: ``(row, col)`` of the start.
        goal_rc: ``(row, col)`` of the goal.
        resolution_m: Cell side [m/px], to express the length in metres.

    Returns:
        The path, or ``None`` when start or goal is blocked or off the grid, or no path
        exists.
    """
    free = np.ascontiguousarray(free, dtype=np.bool_)
    if not _check(free, start_rc, goal_rc):
        return None
    cost, parent = _astar_kernel(
        free,
        int(start_rc[0]),
        int(start_rc[1]),
        int(goal_rc[0]),
        int(goal_rc[1]),
        _MOVES,
        _CONNECTIVITY_CHECK_AFTER,
    )
    if not np.isfinite(cost):
        return None
    w = free.shape[1]
    cells = _unwind(parent, start_rc[0] * w + start_rc[1], goal_rc[0] * w + goal_rc[1], w)
    return GridPath(cells=cells, length_m=float(cost) * resolution_m)


def shortest_path_reference(
    free: np.ndarray,
    start_rc: tuple[int, int],
    goal_rc: tuple[int, int],
    resolution_m: float,
) -> GridPath | None:
    """Plain-Python Dijkstra with the same moves: the tests' reference (slow)."""
    free = np.asarray(free, dtype=bool)
    if not _check(free, start_rc, goal_rc):
        return None
    h, w = free.shape
    dist = {tuple(start_rc): 0.0}
    parent: dict[tuple[int, int], tuple[int, int]] = {}
    queue = [(0.0, tuple(start_rc))]
    done: set[tuple[int, int]] = set()
    while queue:
        d, (r, c) = heapq.heappop(queue)
        if (r, c) in done:
            continue
        done.add((r, c))
        if (r, c) == tuple(goal_rc):
            break
        for k, (dr, dc) in enumerate(_MOVES.tolist()):
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or not free[nr, nc]:
                continue
            if k >= 4 and (not free[r + dr, c] or not free[r, c + dc]):
                continue
            nd = d + (SQRT2 if k >= 4 else 1.0)
            if nd < dist.get((nr, nc), math.inf):
                dist[(nr, nc)] = nd
                parent[(nr, nc)] = (r, c)
                heapq.heappush(queue, (nd, (nr, nc)))
    goal = tuple(goal_rc)
    if goal not in dist:
        return None
    cells = [goal]
    while cells[-1] != tuple(start_rc):
        cells.append(parent[cells[-1]])
    cells.reverse()
    return GridPath(cells=np.asarray(cells, dtype=np.int64), length_m=dist[goal] * resolution_m)


def path_length_m(cells: np.ndarray, resolution_m: float) -> float:
    """Length [m] of a polyline through ``(N, 2)`` cells."""
    if len(cells) < 2:
        return 0.0
    steps = np.diff(np.asarray(cells, dtype=float), axis=0)
    return float(np.hypot(steps[:, 0], steps[:, 1]).sum() * resolution_m)
