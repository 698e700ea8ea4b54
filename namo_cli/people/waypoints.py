"""Where pedestrians walk to: doors, corridor ends and junctions of a static occupancy grid.

People walk between destinations a building suggests: the doors between rooms, the ends
of corridors (and the inner ends of rooms), and corridor junctions. All three are read
off the skeleton of the free space that a person's centre may reach:

1. ``walkable`` = cells whose clearance (distance to the nearest obstacle cell centre,
   off-map counts as obstacle) is at least ``radius_m + clearance_margin_m``; only its
   largest 4-connected component is kept, so every waypoint is reachable from every other.
2. Its skeleton (scikit-image ``skeletonize``) is pruned: a branch that runs from an
   endpoint to a junction and whose endpoint lies within ``spur_clearance_m`` of the edge
   of ``walkable`` is a corner spur (a convex corner's medial axis runs into the corner) and
   is removed, repeatedly, until none is left. A corridor's dead end then becomes an
   endpoint on its centre line, half a corridor width from the end wall.
3. Kinds, in priority order:

   * ``door``: a bottleneck of the free space: a skeleton cell whose clearance is the
     smallest of the skeleton cells within ``door_window_m``, at most half of
     ``door_max_width_m``, while some skeleton cell in that window is ``door_rise_m``
     wider. Corridor mouths and gaps between furniture and a wall count too: the free
     space widens there. One per cluster.
   * ``end``: endpoints of the pruned skeleton (corridor ends, room interiors).
   * ``junction``: branch points of the pruned skeleton (corridor crossings), when
     ``include_junctions``.

4. Greedy suppression keeps, in priority order, waypoints at least ``min_separation_m``
   apart. Beyond ``max_count`` a random subset is kept (the only use of ``rng`` besides
   the fallback); below ``min_count`` (a room without structure) walkable cells are
   added by farthest-point sampling from those found (from a random cell if none).

The result is deterministic for a given grid, config and generator state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from skimage.morphology import skeletonize

from namo_cli.errors import ParamsError, SceneError
from namo_cli.geometry.grid import GridSpec
from namo_cli.geometry.inflate import distance_to_obstacles_m

KINDS = ("door", "end", "junction", "random")

# The 8 neighbours in ring order (for crossing numbers) as (drow, dcol).
_RING = ((-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1))


@dataclass(frozen=True)
class WaypointConfig:
    """How waypoints are read off a static grid.

    Attributes:
        radius_m: Person disc radius [m]; waypoints have at least this clearance.
        clearance_margin_m: Extra clearance of the walkable space [m].
        door_max_width_m: Bottlenecks wider than this are not doors [m].
        door_window_m: Half-side of the window in which a door is the narrowest point [m].
        door_rise_m: How much wider the free space must get within the window [m].
        spur_clearance_m: A branch ending this close to the walkable edge is a corner spur [m].
        min_separation_m: Minimum distance between two waypoints [m].
        include_junctions: Whether corridor junctions are waypoints.
        min_count: Fewer waypoints are topped up with random walkable cells.
        max_count: More waypoints are subsampled at random.
    """

    radius_m: float = 0.25
    clearance_margin_m: float = 0.05
    door_max_width_m: float = 1.4
    door_window_m: float = 0.6
    door_rise_m: float = 0.15
    spur_clearance_m: float = 0.075
    min_separation_m: float = 1.0
    include_junctions: bool = True
    min_count: int = 2
    max_count: int = 24

    def __post_init__(self) -> None:
        if self.radius_m <= 0 or self.clearance_margin_m < 0:
            raise ParamsError("waypoints: radius_m must be > 0 and clearance_margin_m >= 0")
        if self.min_separation_m <= 0 or self.door_window_m <= 0:
            raise ParamsError("waypoints: min_separation_m and door_window_m must be > 0")
        if not 2 <= self.min_count <= self.max_count:
            raise ParamsError("waypoints: need 2 <= min_count <= max_count")


@dataclass(frozen=True)
class Waypoints:
    """Pedestrian destinations.

    Attributes:
        xy: ``(K, 2)`` world positions [m].
        kind: ``K`` labels from :data:`KINDS`.
        clearance_m: ``(K,)`` clearance of each waypoint [m].
    """

    xy: np.ndarray
    kind: tuple[str, ...]
    clearance_m: np.ndarray

    def __len__(self) -> int:
        return len(self.kind)


def _crossings(skel: np.ndarray) -> np.ndarray:
    """``(H, W) int``: 0->1 transitions around each skeleton cell's 8-neighbour ring.

    The crossing number tells endpoints (1) from line cells (2) and junctions (>= 3) even
    on staircase skeletons, where a plain neighbour count says 3 on a line.
    """
    padded = np.pad(skel, 1).astype(np.int8)
    h, w = skel.shape
    ring = [padded[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w] for dr, dc in _RING]
    count = np.zeros((h, w), dtype=np.int16)
    for k in range(8):
        count += (ring[k] == 0) & (ring[(k + 1) % 8] == 1)
    return np.where(skel, count, 0)


def _prune_spurs(skel: np.ndarray, depth_m: np.ndarray, spur_m: float) -> np.ndarray:
    """Remove corner spurs (see module docstring) until none is left."""
    skel = skel.copy()
    h, w = skel.shape
    for _ in range(20):
        cross = _crossings(skel)
        ends = np.argwhere(skel & (cross == 1))
        removed = False
        for r0, c0 in ends:
            if depth_m[r0, c0] >= spur_m:
                continue
            branch = [(int(r0), int(c0))]
            seen = {branch[0]}
            cur = branch[0]
            hit_junction = False
            while True:
                nxt = [
                    (cur[0] + dr, cur[1] + dc)
                    for dr, dc in _RING
                    if 0 <= cur[0] + dr < h
                    and 0 <= cur[1] + dc < w
                    and skel[cur[0] + dr, cur[1] + dc]
                    and (cur[0] + dr, cur[1] + dc) not in seen
                ]
                if not nxt:
                    break
                if any(cross[p] >= 3 for p in nxt):
                    hit_junction = True
                    break
                # Prefer a straight neighbour so the walk does not jump a staircase step.
                nxt.sort(key=lambda p: abs(p[0] - cur[0]) + abs(p[1] - cur[1]))
                cur = nxt[0]
                seen.add(cur)
                branch.append(cur)
            if hit_junction:
                rows, cols = zip(*branch, strict=True)
                skel[list(rows), list(cols)] = False
                removed = True
        if not removed:
            break
    return skel


def _cluster_best(mask: np.ndarray, score: np.ndarray, join_px: int) -> list[tuple[int, int]]:
    """One cell per cluster of ``mask`` (cells within ``join_px`` join): the lowest score."""
    if not mask.any():
        return []
    grown = ndimage.binary_dilation(mask, iterations=max(join_px, 1))
    labels, n = ndimage.label(grown, structure=np.ones((3, 3)))
    out = []
    for lab in range(1, n + 1):
        cells = np.argwhere(mask & (labels == lab))
        k = int(np.lexsort((cells[:, 1], cells[:, 0], score[cells[:, 0], cells[:, 1]]))[0])
        out.append((int(cells[k, 0]), int(cells[k, 1])))
    return out


def _doors(skel: np.ndarray, clear: np.ndarray, config: WaypointConfig, res: float) -> np.ndarray:
    """``(H, W) bool`` door candidates on the skeleton (see module docstring)."""
    size = 2 * round(config.door_window_m / res) + 1
    on_skel_min = np.where(skel, clear, np.inf)
    on_skel_max = np.where(skel, clear, -np.inf)
    local_min = ndimage.minimum_filter(on_skel_min, size=size, mode="constant", cval=np.inf)
    local_max = ndimage.maximum_filter(on_skel_max, size=size, mode="constant", cval=-np.inf)
    return (
        skel
        & (clear <= local_min + 1e-9)
        & (local_max - clear >= config.door_rise_m)
        & (clear <= config.door_max_width_m / 2.0)
    )


def find_waypoints(
    static: np.ndarray, spec: GridSpec, config: WaypointConfig, rng: np.random.Generator
) -> Waypoints:
    """Doors, corridor ends and junctions of the free space of ``static``.

    Args:
        static: ``(H, W) bool`` static occupancy, True = obstacle.
        spec: The grid.
        config: Detection parameters.
        rng: Used only to subsample beyond ``max_count`` and to top up below ``min_count``.

    Returns:
        The waypoints, all in one 4-connected component of the walkable space.

    Raises:
        SceneError: No cell of the grid has room for a person.
    """
    res = spec.resolution_m
    clear = distance_to_obstacles_m(np.asarray(static, dtype=bool), res)
    need = config.radius_m + config.clearance_margin_m
    walkable = clear >= need
    labels, n = ndimage.label(walkable)
    if n == 0:
        raise SceneError(f"no cell has {need:.2f} m clearance: no room for pedestrians")
    sizes = np.bincount(labels.ravel())[1:]
    walkable = labels == int(np.argmax(sizes)) + 1
    depth = np.where(walkable, clear - need, 0.0)

    skel = _prune_spurs(skeletonize(walkable), depth, config.spur_clearance_m)
    cross = _crossings(skel)
    join_px = max(1, round(0.2 / res))
    found: list[tuple[str, tuple[int, int]]] = []
    found += [
        ("door", rc) for rc in _cluster_best(_doors(skel, clear, config, res), clear, join_px)
    ]
    found += [("end", rc) for rc in _cluster_best(skel & (cross <= 1), -clear, join_px)]
    if config.include_junctions:
        found += [("junction", rc) for rc in _cluster_best(skel & (cross >= 3), -clear, join_px)]

    kept: list[tuple[str, tuple[int, int]]] = []
    min_px2 = (config.min_separation_m / res) ** 2
    for kind, (r, c) in found:
        if all((r - r2) ** 2 + (c - c2) ** 2 >= min_px2 for _, (r2, c2) in kept):
            kept.append((kind, (r, c)))
    if len(kept) > config.max_count:
        pick = np.sort(rng.choice(len(kept), size=config.max_count, replace=False))
        kept = [kept[int(k)] for k in pick]
    if len(kept) < config.min_count:
        kept = _top_up(kept, walkable, config, rng, res)

    cells = np.array([rc for _, rc in kept], dtype=float).reshape(-1, 2)
    return Waypoints(
        xy=spec.cells_to_world(cells),
        kind=tuple(kind for kind, _ in kept),
        clearance_m=clear[cells[:, 0].astype(int), cells[:, 1].astype(int)],
    )


def _top_up(
    kept: list[tuple[str, tuple[int, int]]],
    walkable: np.ndarray,
    config: WaypointConfig,
    rng: np.random.Generator,
    res: float,
) -> list[tuple[str, tuple[int, int]]]:
    """Add walkable cells by farthest-point sampling up to ``min_count``."""
    cells = np.argwhere(walkable)
    kept = list(kept)
    if not kept:
        r, c = cells[int(rng.integers(len(cells)))]
        kept.append(("random", (int(r), int(c))))
    d2 = np.full(len(cells), np.inf)
    for _, (r, c) in kept:
        d2 = np.minimum(d2, (cells[:, 0] - r) ** 2 + (cells[:, 1] - c) ** 2)
    while len(kept) < config.min_count:
        k = int(np.argmax(d2))
        if d2[k] * res * res < config.min_separation_m**2:
            break  # the walkable space is too small for another waypoint
        r, c = cells[k]
        kept.append(("random", (int(r), int(c))))
        d2 = np.minimum(d2, (cells[:, 0] - r) ** 2 + (cells[:, 1] - c) ** 2)
    return kept
