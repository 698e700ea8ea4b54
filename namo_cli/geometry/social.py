"""The social cost map of eq. (2)-(3): where a moved obstacle would bother people most.

After Renault et al. (IROS 2020), whose public implementation (namosim,
``namosim/world/social_topological_occupation_cost_grid.py``, ``compute_social_costmap``)
fixes what the paper leaves open:

1. ``d_obs``: the Euclidean distance transform of free space.
2. The skeleton of free space (namosim thins it with ``skimage.morphology.thin``).
3. Each skeleton cell gets ``f_conv(space allowance)``, piecewise linear through
   (0, 1.0), (0.275, 1.0), (0.45, 0.90), (0.70, 0.78), (0.90, 0.70), (1.20, 0.60),
   (1.50, 0.50) and 0.50 beyond; namosim feeds it ``d_obs`` itself (the half-width),
   eq. (3) as printed writes ``d_allow = 2 d_obs`` (:attr:`SocialParams.allowance`).
4. The value spreads from the skeleton to the rest of free space as a breadth-first
   wavefront over the 4-neighbourhood, through free cells only: a cell of ring ``k + 1``
   takes ``decay * min`` of its ring-``k`` neighbours. namosim uses ``decay = 0.95`` per
   ring, i.e. per cell, on maps of 0.1 m cells (its S-NAMO worlds); here the decay is
   per metre (:attr:`SocialParams.decay_per_m`) and one ring costs
   ``decay_per_m ** resolution_m``, so the map does not change with the resolution.

We reproduce step 4 exactly (a compiled breadth-first search) rather than with an EDT to
the nearest skeleton cell: the wavefront is geodesic (it does not leak through walls into
the next room), it measures distance in 4-connected steps, and where fronts from two
skeleton branches meet it keeps the smaller value; an EDT would do none of the three.

The result is a cost in ``[0, 1]``: corridor middles and narrow passages cost most, poses
against a wall least. :func:`social_preference` gives ``p_soc = -cost`` for the reward.
"""

from __future__ import annotations

from typing import Literal

import numba
import numpy as np
from skimage.morphology import skeletonize, thin

from namo_cli.geometry.inflate import distance_to_obstacles_m
from namo_cli.params import SocialParams

SkeletonMethod = Literal["skeletonize", "thin"]


def f_conv(allowance_m: np.ndarray, params: SocialParams) -> np.ndarray:
    """The conversion function of eq. (2): social cost of a skeleton cell.

    Piecewise linear through ``(params.f_conv_allowance_m, params.f_conv_cost)``,
    constant beyond the last breakpoint (and before the first).

    Args:
        allowance_m: Space allowance [m], any shape.
        params: The breakpoints.

    Returns:
        Cost in ``[0, 1]``, same shape as ``allowance_m``.
    """
    return np.interp(
        np.asarray(allowance_m, dtype=float),
        np.asarray(params.f_conv_allowance_m, dtype=float),
        np.asarray(params.f_conv_cost, dtype=float),
    )


def free_space_skeleton(free: np.ndarray, method: SkeletonMethod = "skeletonize") -> np.ndarray:
    """The one-cell-wide skeleton of free space; off-map counts as obstacle.

    Args:
        free: ``(H, W) bool``, True = free.
        method: ``"skeletonize"`` (Zhang-Suen thinning, the faster) or ``"thin"``
            (the reference's ``skimage.morphology.thin``). Both are
            topology-preserving thinnings and give near-identical cost maps.

    Returns:
        ``(H, W) bool``, True on the skeleton (a subset of ``free``).
    """
    padded = np.pad(np.asarray(free, dtype=bool), 1, constant_values=False)
    skeleton = skeletonize(padded) if method == "skeletonize" else thin(padded)
    return skeleton[1:-1, 1:-1]


@numba.njit(cache=True)
def _spread_from_skeleton(free, seed, seed_value, ring_decay):
    """Breadth-first wavefront from the seeds over the 4-neighbourhood (see module doc)."""
    h, w = free.shape
    n = h * w
    level = np.full(n, -1, dtype=np.int64)
    value = np.zeros(n)
    queue = np.empty(n, dtype=np.int64)
    tail = 0
    for r in range(h):
        for c in range(w):
            if seed[r, c] and free[r, c]:
                node = r * w + c
                level[node] = 0
                value[node] = seed_value[r, c]
                queue[tail] = node
                tail += 1
    head = 0
    while head < tail:
        node = queue[head]
        head += 1
        r = node // w
        c = node - r * w
        passed = ring_decay * value[node]
        for k in range(4):
            if k == 0:
                nr, nc = r + 1, c
            elif k == 1:
                nr, nc = r - 1, c
            elif k == 2:
                nr, nc = r, c + 1
            else:
                nr, nc = r, c - 1
            if nr < 0 or nr >= h or nc < 0 or nc >= w or not free[nr, nc]:
                continue
            nb = nr * w + nc
            if level[nb] == -1:
                level[nb] = level[node] + 1
                value[nb] = passed
                queue[tail] = nb
                tail += 1
            elif level[nb] == level[node] + 1 and passed < value[nb]:
                # Fronts from two skeleton branches meet: keep the smaller, as the reference.
                value[nb] = passed
    return value.reshape(h, w)


def social_cost_map(
    static: np.ndarray,
    resolution_m: float,
    params: SocialParams,
    skeleton_method: SkeletonMethod = "skeletonize",
) -> np.ndarray:
    """The social occupation cost of every cell of a static map (eq. 2-3).

    Args:
        static: ``(H, W) bool``, True = static obstacle (movable boxes excluded: the map
            describes the building, not its clutter).
        resolution_m: Cell side [m/px].
        params: ``f_conv`` breakpoints, allowance mode and decay per metre.
        skeleton_method: See :func:`free_space_skeleton`.

    Returns:
        ``(H, W) float`` cost in ``[0, 1]``; 0 on obstacle cells (no pose is possible
        there), and 0 on an all-obstacle map.
    """
    free = ~np.asarray(static, dtype=bool)
    d_obs_m = distance_to_obstacles_m(~free, resolution_m)
    allowance_m = d_obs_m if params.allowance == "half_width" else 2.0 * d_obs_m
    skeleton = free_space_skeleton(free, skeleton_method)
    seed_value = np.where(skeleton, f_conv(allowance_m, params), 0.0)
    ring_decay = float(params.decay_per_m) ** float(resolution_m)
    cost = _spread_from_skeleton(
        np.ascontiguousarray(free), np.ascontiguousarray(skeleton), seed_value, ring_decay
    )
    cost[~free] = 0.0
    return cost


def social_preference(cost: np.ndarray) -> np.ndarray:
    """``p_soc = -cost``: the social term of the stock-region reward, in ``[-1, 0]``.

    Args:
        cost: ``(H, W) float`` from :func:`social_cost_map` (or a crop of it).

    Returns:
        ``(H, W) float`` preference, same shape.
    """
    return -np.asarray(cost, dtype=float)


def footprint_social_cost(cost: np.ndarray, footprint: np.ndarray) -> float:
    """Total social cost of the cells a moved box covers, as namosim reports it.

    namosim's ``get_social_costs_stats`` sums the cost map over each moved entity's cells.

    Args:
        cost: ``(H, W) float`` from :func:`social_cost_map`.
        footprint: ``(H, W) bool`` cells of the box at its final pose.

    Returns:
        Sum of the cost over the footprint [cost x cells].
    """
    return float(np.asarray(cost, dtype=float)[np.asarray(footprint, dtype=bool)].sum())
