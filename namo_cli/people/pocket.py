"""Giving way in a standoff: a pocket off the person's route, then wait there.

In a 1 m corridor a robot (0.4 m) and a person (0.5 m) cannot pass each other with the
guard's 0.15 m margin, and at a corner or beside a door the dynamic window's step aside
(:mod:`namo_cli.people.dwa_follow`) can leave the robot standing exactly where the person
must walk: both wait, the person gives up its trip, the next trip leads past the robot
again, and the episode ends on its budget (Table V, simple tier: 4 of 600 light-level
bypass episodes at 08e6960). Backing away from the person (the guard's yield, along the
way the robot came) was tried and reverted (c45120b): it backed the robot into a dead-end
stub whose mouth the person then stood in.

:func:`find_pocket` instead looks for a place the person need not pass: the nearest point
within ``search_m`` of the robot, in reach along a straight segment free of walls, boxes
and people, whose distance to the person's route (the next ``route_m`` of it, from where
the person stands) leaves the robot's disc, the person's and the guard's margin. The
route is the crowd model's own plan for that person: a stand-in for a pedestrian-goal
predictor, and the only place the robot reads a person's intention. The follower drives
there, stands until the route no longer comes near the place it left (the person has
passed or turned away) or ``hold_s`` has passed, then follows its path again. Where no
pocket exists the robot keeps waiting, as before.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from namo_cli.geometry.grid import GridSpec

#: Cell size [m] of the person's passage check (the clearance map, subsampled).
PASSAGE_RESOLUTION_M = 0.05


@dataclass(frozen=True)
class PocketConfig:
    """When and how the follower gives way.

    Attributes:
        after_s: A standoff (the robot waiting, less than ``progress_m`` of progress)
            this long with a person within ``trigger_m`` starts the search [s]; 0: never.
        trigger_m: Centre distance to the nearest person below which a wait is a
            standoff [m].
        progress_m: Progress along the path that ends a standoff [m].
        search_m: Farthest pocket from the robot [m].
        route_m: Length of the person's route that must stay clear [m].
        extra_gap_m: Gap beyond both discs and the guard's margin [m].
        speed_mps: Speed towards the pocket [m/s].
        approach_s: Longest drive to the pocket [s] (the guard may hold it).
        hold_s: Longest stand in the pocket [s].
        min_move_m: Nearer places are no pocket [m].
        max_checks: Candidates tested for the person's passage, nearest first.
        retry_after_s: After a stand that ended on ``hold_s`` (the person did not pass),
            no pocket for this long [s]: the follower's own waiting has its turn.
    """

    after_s: float = 5.0
    trigger_m: float = 1.2
    progress_m: float = 0.3
    search_m: float = 1.5
    route_m: float = 3.0
    extra_gap_m: float = 0.05
    speed_mps: float = 0.3
    approach_s: float = 6.0
    hold_s: float = 15.0
    min_move_m: float = 0.1
    max_checks: int = 200
    retry_after_s: float = 30.0


def route_ahead(start_xy_m: np.ndarray, corners_m: np.ndarray, length_m: float) -> np.ndarray:
    """``(K, 2)`` polyline [m]: the person's position, then its route's corners, cut at
    ``length_m`` of arc."""
    pts = np.vstack([np.asarray(start_xy_m, dtype=float).reshape(1, 2), corners_m.reshape(-1, 2)])
    out = [pts[0]]
    left = length_m
    for a, b in itertools.pairwise(pts):
        seg = float(math.hypot(*(b - a)))
        if seg >= left:
            out.append(a + (b - a) * (left / seg if seg > 0 else 0.0))
            break
        out.append(b)
        left -= seg
    if len(out) == 1:
        out.append(pts[0])
    return np.array(out)


def distance_to_polyline(points_m: np.ndarray, polyline_m: np.ndarray) -> np.ndarray:
    """``(N,)`` distance [m] from each of ``(N, 2)`` points to a ``(K, 2)`` polyline."""
    p = np.asarray(points_m, dtype=float).reshape(-1, 2)
    a, b = polyline_m[:-1], polyline_m[1:]
    ab = b - a  # (S, 2)
    denom = np.maximum((ab * ab).sum(axis=1), 1e-12)
    ap = p[:, None, :] - a[None, :, :]  # (N, S, 2)
    t = np.clip((ap * ab[None]).sum(axis=2) / denom[None], 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.hypot(*(p[:, None, :] - closest).transpose(2, 0, 1)).min(axis=1)


def _clearance_at(clear: np.ndarray, spec: GridSpec, xy: np.ndarray) -> np.ndarray:
    """Clearance [m] of the cells holding ``(..., 2)`` points; 0 off the grid."""
    h, w = clear.shape
    j = np.floor((xy[..., 0] - spec.origin_x_m) / spec.resolution_m).astype(np.int64)
    i = np.floor((xy[..., 1] - spec.origin_y_m) / spec.resolution_m).astype(np.int64)
    inside = (i >= 0) & (j >= 0) & (i < h) & (j < w)
    out = np.zeros(xy.shape[:-1])
    out[inside] = clear[i[inside], j[inside]]
    return out


def find_pocket(
    robot_xy_m: np.ndarray,
    route_m: np.ndarray,
    people_xy_m: np.ndarray,
    people_r_m: np.ndarray,
    clear: np.ndarray,
    spec: GridSpec,
    robot_radius_m: float,
    gap_m: float,
    config: PocketConfig = PocketConfig(),
) -> np.ndarray | None:
    """The nearest place off a person's route, or None.

    Args:
        robot_xy_m: ``(2,)`` the robot's centre [m].
        route_m: ``(K, 2)`` the route to keep clear of (:func:`route_ahead`) [m].
        people_xy_m: ``(N, 2)`` every person's centre [m].
        people_r_m: ``(N,)`` their radii [m].
        clear: ``(H, W)`` clearance from walls and boxes [m]
            (:func:`~namo_cli.people.local_planner.static_clearance`).
        spec: The grid of ``clear``.
        robot_radius_m: The robot's radius [m].
        gap_m: The guard's margin to people [m].
        config: Search radius and extra gap.

    Returns:
        ``(2,)`` the pocket's centre [m], or None where no place qualifies.
    """
    step = max(spec.resolution_m, 0.05)
    radii = np.arange(step, config.search_m + 1e-9, step)
    angles = np.linspace(0.0, 2.0 * np.pi, 36, endpoint=False)
    rr, aa = np.meshgrid(radii, angles, indexing="ij")
    cand = robot_xy_m + np.stack([rr * np.cos(aa), rr * np.sin(aa)], axis=-1).reshape(-1, 2)
    dist = rr.reshape(-1)
    need = robot_radius_m + float(people_r_m.max(initial=0.25)) + gap_m + config.extra_gap_m
    ok = _clearance_at(clear, spec, cand) >= robot_radius_m + 0.01
    ok &= distance_to_polyline(cand, route_m) >= need
    if len(people_xy_m):
        d_people = np.hypot(*(cand[:, None, :] - people_xy_m[None]).transpose(2, 0, 1))
        ok &= (d_people - people_r_m[None]).min(axis=1) >= robot_radius_m + gap_m + 0.01
    person_r = float(people_r_m.max(initial=0.25))
    if can_pass(robot_xy_m, route_m, clear, spec, person_r, need):
        return None  # the robot is not what holds the person up: moving would not help
    ok &= dist >= config.min_move_m
    tried = 0
    for k in np.argsort(np.where(ok, dist, np.inf), kind="stable"):
        if not ok[k] or tried >= config.max_checks:
            return None
        free = _segment_free(
            robot_xy_m, cand[k], people_xy_m, people_r_m, clear, spec, robot_radius_m, gap_m
        )
        if not free:
            continue
        tried += 1
        if can_pass(cand[k], route_m, clear, spec, person_r, need):
            return cand[k]
    return None


def can_pass(
    robot_xy_m: np.ndarray,
    route_m: np.ndarray,
    clear: np.ndarray,
    spec: GridSpec,
    person_r_m: float,
    block_r_m: float,
) -> bool:
    """Whether a person can walk from the start of ``route_m`` to its end with the robot
    standing at ``robot_xy_m``: both in one connected part of the cells with clearance
    ``person_r_m`` [m], less a disc of
    ``block_r_m`` [m] round the robot (a window round the
    three points; the route's own segments may cut a corner the person walks round)."""
    pts = np.vstack([route_m[:1], route_m[-1:], robot_xy_m.reshape(1, 2)])
    stride = max(1, round(PASSAGE_RESOLUTION_M / spec.resolution_m))
    res = spec.resolution_m
    pad = 1.0 + block_r_m
    lo = spec.world_to_cell(pts[:, 0].min() - pad, pts[:, 1].min() - pad)
    hi = spec.world_to_cell(pts[:, 0].max() + pad, pts[:, 1].max() + pad)
    i0, j0 = max(lo[0], 0), max(lo[1], 0)
    i1, j1 = min(hi[0] + 1, clear.shape[0]), min(hi[1] + 1, clear.shape[1])
    ys = spec.origin_y_m + (np.arange(i0, i1, stride) + 0.5) * res
    xs = spec.origin_x_m + (np.arange(j0, j1, stride) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    free = clear[i0:i1:stride, j0:j1:stride] >= person_r_m
    # A person standing closer to a wall is still where they are, and a route may end
    # closer to one than the gap they keep while walking.
    for x, y in (route_m[0], route_m[-1]):
        free |= np.hypot(gx - x, gy - y) <= 0.15
    free &= np.hypot(gx - robot_xy_m[0], gy - robot_xy_m[1]) > block_r_m
    labels, _ = ndimage.label(free)

    def label_at(xy: np.ndarray) -> int:
        row, col = spec.world_to_cell(float(xy[0]), float(xy[1]))
        i, j = (row - i0) // stride, (col - j0) // stride
        if not (0 <= i < labels.shape[0] and 0 <= j < labels.shape[1]):
            return 0
        return int(labels[i, j])

    start, end = label_at(route_m[0]), label_at(route_m[-1])
    return start != 0 and start == end


def _segment_free(
    a: np.ndarray,
    b: np.ndarray,
    people_xy_m: np.ndarray,
    people_r_m: np.ndarray,
    clear: np.ndarray,
    spec: GridSpec,
    robot_radius_m: float,
    gap_m: float,
) -> bool:
    """The robot's disc can slide from ``a`` to ``b``: clear of walls, boxes and people
    (never inside the guard's margin ``gap_m`` of a person, unless already there)."""
    n = max(2, math.ceil(float(math.hypot(*(b - a))) / 0.025) + 1)
    pts = a + (b - a) * np.linspace(0.0, 1.0, n)[:, None]
    # The start may already be closer to a wall than the radius (stood aside flush).
    if (_clearance_at(clear, spec, pts[1:]) < robot_radius_m - 0.02).any():
        return False
    if len(people_xy_m):
        d = np.hypot(*(pts[:, None, :] - people_xy_m[None]).transpose(2, 0, 1)) - people_r_m[None]
        # Moving away from someone already close is allowed; never closer than the start.
        start_gap = d[0].min()
        if (d.min(axis=1) < min(start_gap, robot_radius_m + gap_m) - 1e-9).any():
            return False
    return True
