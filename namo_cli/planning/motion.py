"""Pull paths: motion planning for the robot with the box attached (paper III-D).

Once loaded, robot and box move as one rigid body: the box is held at a fixed offset
from the robot's centre and turns with the robot's yaw. A pull path is planned for that
compound footprint on a lattice of ``(heading, row, col)`` states around the box:

* translations to the 8 neighbouring cells (cost: the step length),
* rotations by one heading step about the robot's centre (cost: the arc the box centre
  travels), checked also at the half step so the swept area is covered;
* the configuration-space obstacle of each heading is where the compound's footprint
  overlaps the obstacle grid (:mod:`.cspace`: exact, on packed rows).

The goal is the box centre at the stock pose with the box's footprint as proposed, i.e.
the box turned by a multiple of its symmetry angle (90 degrees for a square box, 180
otherwise), or at the stock yaw a turned pose asks for (:mod:`.turned_pull`). The
planner works in a local window around the box so a plan costs about ten milliseconds.
"""

from __future__ import annotations

import math
from collections.abc import MutableMapping
from dataclasses import dataclass

import numba
import numpy as np

from namo_cli.geometry.astar import heap_pop, heap_push
from namo_cli.geometry.grid import GridSpec, crop_window
from namo_cli.planning.cspace import (
    FootprintOverlap,
    clearance_disc,
    compound_box,
    compound_disc,
    compound_half_px,
    raster_runs,
)
from namo_cli.planning.turned_pull import goal_headings


@dataclass(frozen=True)
class PullPlan:
    """A pull path.

    Attributes:
        robot_poses: ``(N, 3)`` robot ``(x [m], y [m], yaw [rad])`` from the grasp pose to
            the drop-off pose; yaw is the robot's absolute yaw.
        box_poses: ``(N, 3)`` box ``(x, y, yaw)`` along the path.
        length_m: Distance the robot's centre travels [m].
    """

    robot_poses: np.ndarray
    box_poses: np.ndarray
    length_m: float


@numba.njit(cache=True)
def _lattice_astar(free, start, goals, rot_cost, sweep_free, move_ok):
    n_head, h, w = free.shape
    n = n_head * h * w
    # Only the states reached are ever read: `seen` (zero pages, lazily mapped) stands
    # for g = inf, so a window of 16 x 241^2 states is not filled on every call.
    g = np.empty(n)
    parent = np.empty(n, dtype=np.int64)
    seen = np.zeros(n, dtype=np.bool_)
    closed = np.zeros(n, dtype=np.bool_)
    cap = 12 * n + 1
    keys = np.empty(cap)
    vals = np.empty(cap, dtype=np.int64)
    sqrt2 = math.sqrt(2.0)
    is_goal = np.zeros(n, dtype=np.bool_)
    for i in range(goals.shape[0]):
        is_goal[goals[i]] = True
    goal_rc = np.empty((goals.shape[0], 2), dtype=np.int64)
    for i in range(goals.shape[0]):
        rem = goals[i] % (h * w)
        goal_rc[i, 0] = rem // w
        goal_rc[i, 1] = rem % w
    g[start] = 0.0
    seen[start] = True
    size = 1
    keys[0] = 0.0
    vals[0] = start
    found = -1
    while size > 0:
        node, size = heap_pop(keys, vals, size)
        if closed[node]:
            continue
        if is_goal[node]:
            found = node
            break
        closed[node] = True
        k = node // (h * w)
        rem = node - k * h * w
        r = rem // w
        c = rem - r * w
        for m in range(10):
            nk = k
            nr = r
            nc = c
            if m < 8:
                dr = (1, -1, 0, 0, 1, 1, -1, -1)[m]
                dc = (0, 0, 1, -1, 1, -1, 1, -1)[m]
                nr = r + dr
                nc = c + dc
                if not move_ok[k, m]:
                    continue
                if nr < 0 or nr >= h or nc < 0 or nc >= w or not free[k, nr, nc]:
                    continue
                if m >= 4 and (not free[k, r + dr, c] or not free[k, r, c + dc]):
                    continue
                step = sqrt2 if m >= 4 else 1.0
            else:
                if m == 8:
                    nk = (k + 1) % n_head
                    if not sweep_free[k, r, c]:
                        continue
                else:
                    nk = (k - 1 + n_head) % n_head
                    if not sweep_free[nk, r, c]:
                        continue
                if not free[nk, r, c]:
                    continue
                step = rot_cost
            nb = nk * h * w + nr * w + nc
            if closed[nb]:
                continue
            cand = g[node] + step
            if not seen[nb] or cand < g[nb]:
                seen[nb] = True
                g[nb] = cand
                parent[nb] = node
                best = np.inf
                for q in range(goal_rc.shape[0]):
                    ar = abs(nr - goal_rc[q, 0])
                    ac = abs(nc - goal_rc[q, 1])
                    hq = max(ar, ac) + (sqrt2 - 1.0) * min(ar, ac)
                    best = min(best, hq)
                size = heap_push(keys, vals, size, cand + best, nb)
    return found, parent


def plan_pull(
    obstacles: np.ndarray,
    spec: GridSpec,
    robot_xy_m: tuple[float, float],
    robot_yaw_rad: float,
    box_pose: tuple[float, float, float],
    box_size_m: tuple[float, float],
    stock_xy_m: tuple[float, float],
    robot_radius_m: float,
    n_headings: int = 16,
    window_m: float = 6.0,
    *,
    nonholonomic: bool = False,
    end_ok: np.ndarray | None = None,
    clearance_m: float = 0.0,
    stock_yaw_rad: float | None = None,
    cache: MutableMapping | None = None,
) -> PullPlan | None:
    """Plan the pull of an attached box to its stock pose.

    Args:
        obstacles: ``(H, W) bool`` known obstacles (static map and other known boxes, not
            the pulled box).
        spec: The grid of ``obstacles``.
        robot_xy_m: Robot centre at the grasp pose [m].
        robot_yaw_rad: Robot yaw at the grasp [rad].
        box_pose: Box ``(x [m], y [m], yaw [rad])`` at the grasp.
        box_size_m: Box sides [m].
        stock_xy_m: Where the box centre must end [m] (the stock pose; its yaw may be the
            initial one turned by a symmetry angle of the box).
        robot_radius_m: Robot disc radius [m].
        n_headings: Headings of the lattice over a full turn (a multiple of 4).
        window_m: Side of the local planning window around box and stock pose [m].
        nonholonomic: Plan for a differential-drive base (the realistic tier): the
            robot translates only along its heading, forward or in reverse (a pull is
            mostly reversing), and turns in place; see :func:`translation_mask`.
        end_ok: Optional ``(H, W) bool`` on ``spec``: cells where the robot may end the
            pull (e.g. those from which it can still reach its goal); anywhere when None.
        clearance_m: Keep the robot-plus-box footprint this far from obstacles [m].
        stock_yaw_rad: The box's yaw at the stock pose [rad] (a turned stock pose,
            :mod:`namo_cli.planning.turned_pull`); None: its own footprint (own yaw, 180
            degrees, quarter turns of a square box).
        cache: A cache of the box footprints' runs (e.g. the belief's
            ``planning_cache``): the same plans, faster when a box is tried at several
            stock poses from one grasp.

    Returns:
        The plan, or ``None`` when no collision-free pull exists in the window.
    """
    if n_headings % 4:
        raise ValueError("n_headings must be a multiple of 4")
    res = spec.resolution_m
    size_px = int(round(window_m / res)) | 1
    mid_x = (box_pose[0] + stock_xy_m[0]) / 2.0
    mid_y = (box_pose[1] + stock_xy_m[1]) / 2.0
    centre_rc = spec.world_to_cell(mid_x, mid_y)
    local = crop_window(obstacles, centre_rc, size_px, True)
    if clearance_m > 0:
        # Keep the compound footprint this far from obstacles: a box that scrapes a wall
        # is held back by friction while the robot pulls on, and ends off its stock pose.
        local = FootprintOverlap(local).overlaps(clearance_disc(clearance_m, res))
    top, left = centre_rc[0] - size_px // 2, centre_rc[1] - size_px // 2
    lspec = GridSpec(
        (size_px, size_px),
        res,
        spec.origin_x_m + left * res,
        spec.origin_y_m + top * res,
    )
    offset = np.array([box_pose[0] - robot_xy_m[0], box_pose[1] - robot_xy_m[1]])
    # Twice as many footprints as headings: the odd ones check the swept half steps.
    n_fine = 2 * n_headings
    free_fine = np.empty((n_fine, size_px, size_px), dtype=np.bool_)
    local_obstacles = FootprintOverlap(local)
    disc_hits: dict[int, np.ndarray] = {}  # by footprint size: the disc never turns
    for q in range(n_fine):
        theta = 2.0 * math.pi * q / n_fine
        c, s = math.cos(theta), math.sin(theta)
        rotated = (c * offset[0] - s * offset[1], s * offset[0] + c * offset[1])
        half = compound_half_px(rotated, box_size_m, robot_radius_m, res)
        disc = disc_hits.get(half)
        if disc is None:
            disc = local_obstacles.overlaps(compound_disc(half, robot_radius_m, res))
            disc_hits[half] = disc
        box_yaw = box_pose[2] + theta
        key = ("compound_box_runs", rotated, tuple(box_size_m), box_yaw, half, res)
        runs = None if cache is None else cache.get(key)
        if runs is None:
            runs = raster_runs(compound_box(rotated, box_size_m, box_yaw, half, res))
            if cache is not None:
                cache[key] = runs
        box = local_obstacles.overlaps_runs(runs, (half, half), 2 * half + 1)
        free_fine[q] = ~(disc | box)
    free = np.ascontiguousarray(free_fine[0::2])
    sweep_free = np.ascontiguousarray(free_fine[1::2])  # between heading k and k+1

    sr, sc = lspec.world_to_cell(*robot_xy_m)
    if not lspec.contains(sr, sc):
        return None
    # The grasp pose touches the box and may graze the discretised c-space: allow it.
    free[0, sr, sc] = True
    square = abs(box_size_m[0] - box_size_m[1]) < 2 * res
    goals = []
    for k in goal_headings(n_headings, square, box_pose[2], stock_yaw_rad):
        theta = 2.0 * math.pi * k / n_headings
        c, s = math.cos(theta), math.sin(theta)
        gx = stock_xy_m[0] - (c * offset[0] - s * offset[1])
        gy = stock_xy_m[1] - (s * offset[0] + c * offset[1])
        gr, gc = lspec.world_to_cell(gx, gy)
        if end_ok is not None:
            er, ec = spec.world_to_cell(gx, gy)
            if not (spec.contains(er, ec) and end_ok[er, ec]):
                continue
        if lspec.contains(gr, gc) and free[k, gr, gc]:
            goals.append(k * size_px * size_px + gr * size_px + gc)
    if not goals:
        return None
    rot_cost = max(float(np.hypot(*offset)) * 2.0 * math.pi / n_headings / res, 0.5)
    start = sr * size_px + sc
    move_ok = translation_mask(n_headings, robot_yaw_rad, nonholonomic)
    found, parent = _lattice_astar(
        free, start, np.asarray(goals, dtype=np.int64), rot_cost, sweep_free, move_ok
    )
    if found < 0:
        return None
    states = [found]
    while states[-1] != start:
        states.append(int(parent[states[-1]]))
    states.reverse()
    st = np.asarray(states, dtype=np.int64)
    plane = size_px * size_px
    k = st // plane
    rows = (st % plane) // size_px
    cols = st % size_px
    xy = lspec.cells_to_world(np.stack([rows, cols], axis=1))
    theta = 2.0 * math.pi * k / n_headings
    # Exact endpoints: start where the robot is, end with the box exactly on the stock pose.
    xy[0] = robot_xy_m
    c, s = np.cos(theta), np.sin(theta)
    box_x = xy[:, 0] + c * offset[0] - s * offset[1]
    box_y = xy[:, 1] + s * offset[0] + c * offset[1]
    shift = np.array(stock_xy_m) - np.array([box_x[-1], box_y[-1]])
    xy[-1] += shift
    box_x[-1], box_y[-1] = stock_xy_m
    robot_poses = np.column_stack([xy, robot_yaw_rad + theta])
    box_poses = np.column_stack([box_x, box_y, box_pose[2] + theta])
    length = float(np.hypot(*np.diff(xy, axis=0).T).sum())
    return PullPlan(robot_poses=robot_poses, box_poses=box_poses, length_m=length)


#: World direction [rad] of the lattice's 8 translations (row ~ y, col ~ x), in the
#: order of ``_lattice_astar``'s ``dr``/``dc`` tables.
MOVE_ANGLES_RAD = np.arctan2(
    np.array([1, -1, 0, 0, 1, 1, -1, -1], dtype=float),
    np.array([0, 0, 1, -1, 1, -1, 1, -1], dtype=float),
)


def translation_mask(n_headings: int, robot_yaw_rad: float, nonholonomic: bool) -> np.ndarray:
    """``(n_headings, 8) bool``: which of the 8 grid translations each lattice heading allows.

    Holonomic: all of them. Differential drive: at heading ``k`` (absolute yaw
    ``robot_yaw_rad + 2 pi k / n``) only the grid directions within half a heading step
    of the robot's forward or backward axis, so a translation is a straight drive along
    the heading; a heading no grid direction matches can only turn. With a grasp yaw on a
    multiple of 45 degrees the match is exact; otherwise the follower absorbs an error
    below ``pi / n_headings``.
    """
    if not nonholonomic:
        return np.ones((n_headings, 8), dtype=np.bool_)
    yaw = robot_yaw_rad + 2.0 * np.pi * np.arange(n_headings) / n_headings
    diff = yaw[:, None] - MOVE_ANGLES_RAD[None, :]
    # |wrap| to [0, pi], then fold forward and backward together.
    ang = np.abs((diff + np.pi) % (2.0 * np.pi) - np.pi)
    off_axis = np.minimum(ang, np.pi - ang)
    return np.ascontiguousarray(off_axis <= np.pi / n_headings + 1e-9)


def grasp_pose(
    box_pose: tuple[float, float, float],
    box_size_m: tuple[float, float],
    robot_xy_m: tuple[float, float],
    robot_radius_m: float,
    standoff_m: float,
) -> tuple[float, float, float]:
    """Where the robot stands to load a box: before the face that faces the robot.

    Args:
        box_pose: Box ``(x, y, yaw)`` [m, m, rad].
        box_size_m: Box sides ``(along its x, along its y)`` [m].
        robot_xy_m: The robot's current position [m] (it picks the face toward it).
        robot_radius_m: Robot disc radius [m].
        standoff_m: Gap between the robot disc and the face [m].

    Returns:
        Robot ``(x, y, yaw)``, yaw pointing at the box.
    """
    bx, by, yaw = box_pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = robot_xy_m[0] - bx, robot_xy_m[1] - by
    local_x, local_y = c * dx + s * dy, -s * dx + c * dy
    # The face whose outward normal best points at the robot, in box-size-normalised terms.
    if abs(local_x) / box_size_m[0] >= abs(local_y) / box_size_m[1]:
        normal_local = (math.copysign(1.0, local_x), 0.0)
        half = box_size_m[0] / 2.0
    else:
        normal_local = (0.0, math.copysign(1.0, local_y))
        half = box_size_m[1] / 2.0
    nx = c * normal_local[0] - s * normal_local[1]
    ny = s * normal_local[0] + c * normal_local[1]
    dist = half + robot_radius_m + standoff_m
    return (bx + nx * dist, by + ny * dist, math.atan2(-ny, -nx))


def grasp_candidates(
    box_pose: tuple[float, float, float],
    box_size_m: tuple[float, float],
    robot_xy_m: tuple[float, float],
    robot_radius_m: float,
    standoff_m: float,
    lateral_m: tuple[float, ...] = (0.0,),
) -> list[tuple[float, float, float]]:
    """Grasp poses on the box's four faces, the face toward the robot first.

    The first is :func:`~namo_cli.planning.motion.grasp_pose`'s choice; the rest follow
    by the same size-normalised score. Each face is offered at every ``lateral_m``
    offset along it [m] (the gripper may take a face off its middle, e.g. away from a
    wall beside the box). Each pose is ``(x, y, yaw)`` with yaw facing the box.
    """
    bx, by, yaw = box_pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = robot_xy_m[0] - bx, robot_xy_m[1] - by
    local = (c * dx + s * dy, -s * dx + c * dy)
    faces = []
    for axis in (0, 1):
        for sign in (1.0, -1.0):
            score = sign * local[axis] / box_size_m[axis]
            normal = (sign, 0.0) if axis == 0 else (0.0, sign)
            faces.append((score, axis == 1, normal, box_size_m[axis] / 2.0))
    # Ties go to the x faces, as in grasp_pose.
    faces.sort(key=lambda f: (-f[0], f[1]))
    out = []
    for _score, _is_y, (lx, ly), half in faces:
        nx, ny = c * lx - s * ly, s * lx + c * ly
        dist = half + robot_radius_m + standoff_m
        for off in lateral_m:
            # Along the face: the normal turned a quarter.
            out.append((bx + nx * dist - ny * off, by + ny * dist + nx * off, math.atan2(-ny, -nx)))
    return out
