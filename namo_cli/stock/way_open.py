"""Stock poses that keep the way open (issue 13): the acceptance test and its search.

A stock pose off the dilated path can still close the way: the robot is left at the
drop-off in a pocket the box now plugs, or the proposer's path test and the planner
disagree on the clearance (a bare-radius dilation leaves 0.5 m where the planner needs
0.56 m). The only test that cannot disagree with the planner is the planner: a pose is
accepted when, with the box placed there, the planner (same grid, same clearance) still
finds a path from the drop-off to the goal.

That test runs an A* (5-20 ms), so the proposers call it as little as possible
(:func:`first_accepted`): candidates in score order, at most ``max_checks`` of them, and
none within ``spread_m`` of one already rejected (it would fail for the same reason).

:class:`WayOpenTest` is the test itself, the same answer as
``belief.with_box(placed).plan(drop, goal) is not None`` (bit for bit: the same free
map, the same start snapping, the same A*) at a fraction of the cost: the free map
without the box is computed once, and each candidate only subtracts its box's inflated
footprint, computed in a window round it (measured: 1-2 ms a call against 7-10 ms on
the ``doorways`` maps, 7.5 ms against 173 ms on a 900 x 900 map with 10 known boxes).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import distance_transform_edt

from namo_cli.belief import Belief, KnownBox
from namo_cli.geometry.astar import GridPath, shortest_path
from namo_cli.geometry.grid import GridSpec, rasterize_rectangle
from namo_cli.scenes.raster import nearest_free_cell

#: Stock centre ``(x [m], y [m])`` -> the way stays open with the box put down there.
Acceptance = Callable[[tuple[float, float]], bool]


@dataclass(frozen=True)
class AcceptBudget:
    """How hard a proposer tries to satisfy an acceptance test.

    Attributes:
        max_checks: At most this many calls of the test per proposal; when all of them
            reject, the proposer returns ``None`` (no stock pose: removal infinite).
            12 x 5-20 ms bounds the worst case at 60-240 ms, once per decision.
        spread_m: A candidate within this distance [m] of a rejected one is skipped
            untested: a few cm do not reopen a passage the box closes, so the checks
            go to poses elsewhere (measured on ``doorways`` 0-49, path dilated by the
            bare radius: at most 3 checks with 0.1 m, up to 7 with 0).
    """

    max_checks: int = 12
    spread_m: float = 0.1


def first_accepted(
    spec: GridSpec,
    rows: np.ndarray,
    cols: np.ndarray,
    scores: np.ndarray,
    accept: Acceptance,
    budget: AcceptBudget,
) -> tuple[int | None, int]:
    """The best-scoring candidate that ``accept`` accepts, within ``budget``.

    Ties in score go to the lower index, as ``np.argmin`` does, so the first candidate
    tested is the one a proposer without a test returns.

    Args:
        spec: The grid of the candidates.
        rows, cols: ``(N,) int`` candidate centres on ``spec``.
        scores: ``(N,) float`` lower is better.
        accept: The acceptance test, called with the candidate's cell centre [m].
        budget: Checks allowed and the skip distance.

    Returns:
        ``(index into rows/cols or None, calls of accept made)``.
    """
    order = np.argsort(scores, kind="stable")
    r, c = rows[order].astype(np.float64), cols[order].astype(np.float64)
    alive = np.ones(order.size, dtype=bool)
    skip_px2 = (budget.spread_m / spec.resolution_m) ** 2
    checks, at = 0, 0
    while checks < budget.max_checks:
        left = np.flatnonzero(alive[at:])
        if left.size == 0:
            break
        at += int(left[0])
        checks += 1
        if accept(spec.cell_to_world(int(r[at]), int(c[at]))):
            return int(order[at]), checks
        alive &= (r - r[at]) ** 2 + (c - c[at]) ** 2 > skip_px2
    return None, checks


@dataclass(eq=False)
class WayOpenTest:
    """``accept(xy)``: with ``box`` put down at ``xy`` (its yaw kept), does the planner of
    ``belief`` still find a path from the drop-off to the goal?

    With ``slack_m = 0``, exactly ``belief.with_box(placed).plan(drop_off(xy), goal_xy_m)
    is not None``: the box's own old entry is replaced, the boxes decided about stay
    obstacles, the clearance is the belief's ``robot_radius_m + margin_m``. A positive
    slack keeps that much more clearance from the placed box only: a box put down a few
    cm off its stock pose (the pull ends where physics leaves it) then still leaves the
    way open.

    Attributes:
        belief: The robot's map (with the strategies' margin).
        box: The box to be stored (its name, yaw and size are used).
        goal_xy_m: Goal [m].
        drop_off: Stock centre [m] -> where the robot stands after unloading [m]
            (``decision.drop_off_xy``).
        slack_m: Extra clearance from the placed box [m] (0: the planner's own test).
        paths: The path found for each accepted pose, by stock centre: the removal
            estimate may reuse it instead of planning again.
    """

    belief: Belief
    box: KnownBox
    goal_xy_m: tuple[float, float]
    drop_off: Callable[[tuple[float, float]], tuple[float, float]]
    slack_m: float = 0.0
    paths: dict[tuple[float, float], GridPath] = field(default_factory=dict)

    def __post_init__(self) -> None:
        b = self.belief
        self._clearance_m = b.robot_radius_m + b.margin_m
        self._free: np.ndarray | None = None  # on the first call: a proposer may need none
        self._goal = b.spec.world_to_cell(*self.goal_xy_m)
        self._box_clearance_m = self._clearance_m + self.slack_m
        self._pad = int(np.ceil(self._box_clearance_m / b.spec.resolution_m)) + 2

    def _base_free(self) -> np.ndarray:
        """The free map without the box (every other box decided about stays)."""
        if self._free is None:
            b = self.belief
            self._free = b.free((set(b.avoid) - {self.box.name}) & set(b.boxes))
        return self._free

    def placed_free(self, xy: tuple[float, float]) -> np.ndarray:
        """``(H, W) bool`` the planner's free map with the box at ``xy``."""
        spec = self.belief.spec
        mask = rasterize_rectangle(spec, xy, self.box.size_m, self.box.pose[2])
        free = self._base_free().copy()
        hit = np.argwhere(mask)
        if hit.size == 0:
            return free
        (r0, c0), (r1, c1) = hit.min(axis=0) - self._pad, hit.max(axis=0) + self._pad
        r0, c0 = max(int(r0), 0), max(int(c0), 0)
        r1, c1 = min(int(r1), spec.shape[0] - 1), min(int(c1), spec.shape[1] - 1)
        window = mask[r0 : r1 + 1, c0 : c1 + 1]
        # Every cell within the clearance of the box lies in the window, so the window's
        # distance transform is exact where it matters (and off-map stays the base's).
        near = distance_transform_edt(~window) * spec.resolution_m <= self._box_clearance_m
        free[r0 : r1 + 1, c0 : c1 + 1] &= ~near
        return free

    def plan(self, xy: tuple[float, float]) -> GridPath | None:
        """The planner's path from the drop-off to the goal with the box at ``xy``."""
        spec = self.belief.spec
        free = self.placed_free(xy)
        start = _nearest_free(free, spec, self.drop_off(xy), 2 * self._pad)
        if start is None or not spec.contains(*self._goal) or not free[self._goal]:
            return None
        return shortest_path(free, start, self._goal, spec.resolution_m)

    def __call__(self, xy: tuple[float, float]) -> bool:
        path = self.plan(xy)
        if path is not None:
            self.paths[(float(xy[0]), float(xy[1]))] = path
        return path is not None


def _nearest_free(
    free: np.ndarray, spec: GridSpec, xy: tuple[float, float], reach_px: int
) -> tuple[int, int] | None:
    """:func:`nearest_free_cell`'s answer, looked for first within ``reach_px`` of the point.

    The drop-off lies beside the box, a few cells from free space: scanning the whole map
    for it was half the test's time on a 900 x 900 map. The answer is the same: every cell
    at most ``reach_px`` away lies in the window, and the window keeps the map's row-major
    order, so ties go to the same cell.
    """
    r, c = spec.world_to_cell(*xy)
    h, w = free.shape
    r0, r1 = max(r - reach_px, 0), min(r + reach_px, h - 1)
    c0, c1 = max(c - reach_px, 0), min(c + reach_px, w - 1)
    if r0 <= r1 and c0 <= c1:
        rows, cols = np.nonzero(free[r0 : r1 + 1, c0 : c1 + 1])
        if rows.size:
            d2 = (rows + r0 - r) ** 2 + (cols + c0 - c) ** 2
            k = int(np.argmin(d2))
            if d2[k] <= reach_px**2:
                return int(rows[k] + r0), int(cols[k] + c0)
    return nearest_free_cell(free, spec, *xy)
