"""Known free space as stock space (issue 13): stock poses the robot knows but does not see.

The static map is known (the paper's assumption); only the movables are unknown. A stock
pose in free space of the static map that is not in line of sight at the detection (an
alcove beyond the box, round a corner) is a pose the robot may use, at a risk: an unseen
movable may stand there.

**When.** Only when the configured proposer accepts no pose in the visible stock space
(:func:`namo_cli.strategies.propose_stock`): otherwise nothing here runs.

**Where.** The known stock space is free in the known static map, off every known box
(the detected box's own footprint is clear: it is the one being moved) and farther than
:data:`UNMAPPED_REACH_M` from any lidar return of the detection's scan that the map does
not explain (something unmapped stands there), with the visible space's clearance rule
(more than the pull's clearance, ``namo_cli.removal.types.PULL_CLEARANCE_M``, from
anything not in it: :func:`clear_space`). Candidates are the poses valid there (envelope
in that space, off the dilated path) that the visible search could not take (at least one
envelope cell outside the visible stock space), in the proposer's own window, scored as
the search proposer scores (distance to the box + social weight x social cost), and
accepted by the same way-open test (:class:`~namo_cli.stock.way_open.WayOpenTest`) within
the same budget. The search is the brute-force ``search`` proposer whatever the
configured one is: the RL policy was trained on visible space only (its window is its
search fallback's). Out of view the way-open test is not enough: a pull that turns the
box into an alcove ends elsewhere than the grasp offset predicts, possibly in the alcove
behind the box it put down. So a pose is accepted only when the removal can be planned
and the way is open from where its pull really ends, also with the box put down a few cm
off (:class:`PulledOpen`).

**Turned.** A square box: the search above, nothing more. A non-square box may also be
stored turned a quarter (:mod:`namo_cli.stock.turned`: it enters an alcove shallower than
robot + standoff + box only sideways), and a flush pull (no clearance kept, the simple
tier's last resort) scrapes where no one sees it and sticks (measured: the 180-degree
turn of ``corridor_alcove_001``). So, in order, the first accepted of: own footprint with
a clearance pull; turned with a clearance pull; own footprint, flush pull allowed (the
pose the search above gave before turned poses existed); turned, flush allowed. The
order is the same for every detection; square boxes (every paper scene) never reach a
turned pose.

**Cost.** An unseen pose may hold a movable. The risk is priced as an expected time::

    penalty_s = unseen_occupied_p * share * unseen_revisit_s

with ``share`` the part of the envelope outside the visible stock space, in (0, 1];
``unseen_occupied_p`` (``stock.unseen_occupied_p``, default 0.2) the probability that a
wholly unseen envelope holds a movable; ``unseen_revisit_s`` (``stock.unseen_revisit_s``,
default 10 s) the time lost when it does (the approach made for nothing, a decision made
again). ``ours`` adds the penalty to its removal estimate; ``removal`` and the oracle use
the pose as it is. The decision records ``stock_unseen = 1``, the share and the penalty
(:func:`unseen_parts`; the episode's decision entry also has ``stock_unseen``).

**Revisit.** A removal to an unseen pose first walks to the grasp, scanning at every
monitor tick (``EpisodeRunner._approach_unseen``), then plans the removal again from
there. What triggers a revisit (the box becomes undecided again, is detected at once and
decided anew from where the robot stands, with the pose and its surroundings excluded:
:func:`excluding`):

* the pose is seen taken (:class:`StockWatch`): a known box (one detected on the way) in
  the box's footprints along the planned pull or at the pose, or a lidar return there
  that the map does not explain;
* the removal proves unreachable: it cannot be planned, at the decision's start or again
  from the grasp.

A movable first seen during the pull is not watched for (the platform's recovery applies).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.ndimage import binary_erosion, distance_transform_edt

from namo_cli.belief import Belief, KnownBox, Scan
from namo_cli.geometry.grid import GridSpec, rasterize_rectangle, rectangle_window
from namo_cli.planning.turned_pull import stock_yaw_of
from namo_cli.stock.proposers import SearchProposer, StockProposal, StockProposer, UnseenStock
from namo_cli.stock.pulled_open import (
    PUT_DOWN_SLACK_M,
    Excluding,
    PulledOpen,
    excluding,
    exclusion_radius_m,
)
from namo_cli.stock.situation import StockSituation
from namo_cli.stock.turned import is_square, propose_turned
from namo_cli.stock.way_open import Acceptance, AcceptBudget

__all__ = [
    "PUT_DOWN_SLACK_M",
    "Excluding",
    "KnownSpaceSearch",
    "KnownSpaceSituation",
    "PulledOpen",
    "StockWatch",
    "clear_space",
    "excluding",
    "exclusion_radius_m",
    "unmapped_space",
    "unseen_parts",
]

XY = tuple[float, float]
#: The pull's clearance [m]: ``namo_cli.removal.types.PULL_CLEARANCE_M`` is a layer up
#: (the strategies pass theirs; a unit test holds the two equal).
PULL_CLEARANCE_M = 0.03


def clear_space(space: np.ndarray, resolution_m: float, clearance_m: float) -> np.ndarray:
    """``(H, W) bool`` the cells of ``space`` more than ``clearance_m`` [m] from its outside
    (a box set down flush against a wall cannot be pulled there without scraping it)."""
    # A cell is more than clearance_m from the outside when every cell within
    # clearance_m of it is inside: an erosion by that disc, as the distance transform's
    # own sqrt(di^2 + dj^2) x resolution measures it, with the map's edge not outside.
    reach = int(math.floor(clearance_m / resolution_m)) + 1
    i, j = np.mgrid[-reach : reach + 1, -reach : reach + 1]
    disc = np.sqrt((i * i + j * j).astype(np.float64)) * resolution_m <= clearance_m
    return space & binary_erosion(space, structure=disc, border_value=1)


@dataclass(frozen=True, eq=False)
class KnownSpaceSituation(StockSituation):
    """A stock situation on the known stock space (``visible``), less what the visible
    search covered: a centre is valid when its envelope lies there, off the dilated path,
    not wholly in ``seen`` and not within ``exclude_m`` of an ``excluded`` pose.

    Attributes:
        seen: ``(H, W) bool`` the visible stock space of the same detection.
        excluded: Stock centres [m] revisited away for this box.
        exclude_m: Radius of an exclusion [m].
    """

    seen: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    excluded: tuple[XY, ...] = ()
    exclude_m: float = 0.0

    def _seen_situation(self) -> StockSituation:
        """The visible search's situation: the same detection on the visible stock space."""
        return StockSituation(
            self.spec,
            self.seen,
            self.path_dilated,
            self.box_pose,
            self.box_size_m,
            self.social_cost,
            self.robot_xy_m,
        )

    def _not_excluded(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """``(N,) bool`` which centres lie farther than ``exclude_m`` from every excluded one."""
        keep = np.ones(rows.shape, dtype=bool)
        if self.excluded and rows.size:
            xy = self.spec.cells_to_world(np.stack([rows, cols], axis=1))
            for ex, ey in self.excluded:
                keep &= np.hypot(xy[:, 0] - ex, xy[:, 1] - ey) > self.exclude_m
        return keep

    def valid_centres(self, window_px: int) -> tuple[np.ndarray, np.ndarray]:
        rows, cols = super().valid_centres(window_px)
        # The seen stock space lies in the known one, so a centre valid on the seen space
        # (in the same window) is valid here too: drop exactly those.
        seen_rows, seen_cols = self._seen_situation().valid_centres(window_px)
        seen = np.zeros(self.spec.shape, dtype=bool)
        seen[seen_rows, seen_cols] = True
        keep = ~seen[rows, cols] & self._not_excluded(rows, cols)
        return rows[keep], cols[keep]

    def is_valid(self, cell: tuple[int, int]) -> bool:
        if not super().is_valid(cell) or self._seen_situation().is_valid(cell):
            return False
        return bool(self._not_excluded(np.array([cell[0]]), np.array([cell[1]])).all())

    def unseen_share(self, cell: tuple[int, int]) -> float:
        """Share of the envelope centred on ``cell`` outside the visible stock space."""
        envelope = self.envelope_at(cell)
        n = int(envelope.sum())
        return float((envelope & ~self.seen).sum()) / n if n else 0.0


@dataclass(frozen=True)
class KnownSpaceSearch:
    """The known-space fallback: where it searches and what an unseen pose costs.

    Attributes:
        search: The brute-force search run on the known stock space (the proposer's
            window, social weight and acceptance budget).
        occupied_p: Probability that a wholly unseen envelope holds a movable.
        revisit_s: Time lost when it does [s].
        clearance_m: The pull's clearance [m], kept from walls and known boxes.
        prefer_clearance: For a non-square box, a turned pose with a clearance pull goes
            before an own-footprint pose only a flush pull reaches (module docstring,
            **Turned**); False: turned poses only when no own-footprint pose is accepted
            at all.
    """

    search: SearchProposer = field(default_factory=SearchProposer)
    occupied_p: float = 0.2
    revisit_s: float = 10.0
    clearance_m: float = PULL_CLEARANCE_M
    prefer_clearance: bool = True

    @classmethod
    def for_proposer(
        cls,
        proposer: StockProposer,
        occupied_p: float = 0.2,
        revisit_s: float = 10.0,
        clearance_m: float = PULL_CLEARANCE_M,
    ) -> KnownSpaceSearch:
        """The fallback with ``proposer``'s reach: its window, social weight and budget
        (an RL proposer's are its search fallback's)."""
        return cls(search_like(proposer), occupied_p, revisit_s, clearance_m)

    def penalty_s(self, share: float) -> float:
        """The expected time the risk of an unseen movable costs [s] (module docstring)."""
        return self.occupied_p * share * self.revisit_s

    def propose(
        self,
        situation: StockSituation,
        belief: Belief,
        box: KnownBox,
        goal_xy_m: XY,
        accept: Acceptance,
        plan_removal: Callable[[KnownBox, XY], Any] | None = None,
        excluded: Sequence[XY] = (),
        scan: Scan | None = None,
    ) -> StockProposal | None:
        """The best accepted pose in known stock space out of the visible search's reach.

        Args:
            situation: The detection's visible situation (:func:`stock_situation`).
            belief: The map the strategies plan with (its static map and known boxes).
            box: The detected box.
            goal_xy_m: The goal [m].
            accept: The way-open test of the detection.
            plan_removal: Plans the removal to a stock centre from where the robot is
                (the plan, or why none exists). When given, a pose is accepted only when
                the removal can be planned and the way stays open from where its pull
                really ends (:class:`PulledOpen`).
            excluded: Stock centres [m] revisited away for this box.
            scan: The detection's lidar scan: known space near a return the map does not
                explain (:func:`unmapped_space`) is not stock space.

        Returns:
            The pose, with :class:`UnseenStock` set, or ``None``.
        """
        # Free in the known static map, off every known box but the one being moved.
        space = ~belief.obstacles(belief.all_except(box.name))
        if scan is not None:
            space &= ~unmapped_space(scan, belief)
        known = KnownSpaceSituation(
            situation.spec,
            clear_space(space, situation.spec.resolution_m, self.clearance_m),
            situation.path_dilated,
            situation.box_pose,
            situation.box_size_m,
            situation.social_cost,
            situation.robot_xy_m,
            seen=situation.visible,
            excluded=tuple(excluded),
            exclude_m=exclusion_radius_m(situation.box_size_m),
        )
        res = situation.spec.resolution_m

        def own(flush_ok: bool) -> StockProposal | None:
            test = accept
            if plan_removal is not None:
                test = PulledOpen(accept, plan_removal, belief, box, goal_xy_m, flush_ok=flush_ok)
            stock = self.search.propose(known, test)
            if stock is None:
                return None
            share = known.unseen_share(situation.spec.world_to_cell(stock.x_m, stock.y_m))
            return replace(stock, unseen=UnseenStock(share, self.penalty_s(share)))

        if plan_removal is None or is_square(box.size_m, res):
            # Every footprint of a square box is its own: nothing to turn.
            return own(True)
        # A non-square box (module docstring, **Turned**): a pull that keeps its
        # clearance first, by its own footprint, then turned a quarter; one that is flush
        # (out of view it may scrape a wall and stick) only when neither has one.
        for flush_ok in (False, True) if self.prefer_clearance else (True,):
            stock = own(flush_ok) or propose_turned(
                self.search,
                situation,
                known.visible,
                belief,
                box,
                goal_xy_m,
                accept,
                plan_removal,
                self.penalty_s,
                flush_ok,
            )
            if stock is not None:
                return stock
        return None


def search_like(proposer: StockProposer, window_px: int | None = None) -> SearchProposer:
    """The brute-force search with ``proposer``'s social weight and acceptance budget (an
    RL proposer's are its search fallback's), in ``window_px`` [px] (its own window when
    None)."""
    source = getattr(proposer, "fallback", proposer)
    if window_px is None:
        window_px = int(getattr(source, "window_px", SearchProposer.window_px))
    return SearchProposer(
        window_px=window_px,
        social_weight_m=float(getattr(source, "social_weight_m", 0.0)),
        accept_budget=getattr(source, "accept_budget", None) or AcceptBudget(),
    )


def unseen_parts(stock: StockProposal | None) -> dict[str, float]:
    """The decision's record of an unseen pose (empty for a visible one or none)."""
    if stock is None or stock.unseen is None:
        return {}
    u = stock.unseen
    return {
        "stock_unseen": 1.0,
        "stock_unseen_share": u.share,
        "stock_unseen_penalty_s": u.penalty_s,
    }


#: A lidar return this close to the static map or a known box is explained by it [m]
#: (two cells: the wall's rasterisation and the range noise of the realistic tier).
EXPLAINED_M = 0.05
#: An unexplained lidar return is the face of a movable at least this wide (the smallest
#: box side, DESIGN.md): known space within it is not stock space [m].
UNMAPPED_REACH_M = 0.3


#: A return this close to a known box is that box [m]: its pose is an estimate (the
#: realistic tier's box-pose noise, 0.02 m and 0.03 rad std, puts a face 4-5 cm off at
#: 2 sigma), and the box being moved must never count as something on its own way.
EXPLAINED_BY_BOX_M = 0.1


def unexplained(belief: Belief) -> np.ndarray:
    """``(H, W) bool`` farther than :data:`EXPLAINED_M` from the static map and
    :data:`EXPLAINED_BY_BOX_M` from every known box: a lidar return there is something the
    map does not hold."""
    out = belief.static_clear(EXPLAINED_M, edge=False).copy()
    belief.clear_of_boxes(out, belief.boxes, EXPLAINED_BY_BOX_M, off_static=True)
    return out


def return_cells(scan: Scan, spec: GridSpec) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` of the cells where the scan's rays stopped short of their range
    (a real lidar's evidence of an obstacle), on the grid. Returns from people (the scan's
    ``person`` rays, :class:`~namo_cli.sim.lidar.LidarScan`: they move, the robot's tracker
    tells them from boxes) are not obstacles a stock pose must avoid: they walk on."""
    ended = scan.ranges_m < scan.max_range_m - 1e-6
    person = getattr(scan, "person", None)  # LidarScan's; a plain Scan has no people
    if person is not None:
        ended &= ~np.asarray(person, dtype=bool)
    x, y = scan.origin_xy
    r, a = scan.ranges_m[ended], scan.angles_rad[ended]
    cols = np.floor((x + r * np.cos(a) - spec.origin_x_m) / spec.resolution_m).astype(int)
    rows = np.floor((y + r * np.sin(a) - spec.origin_y_m) / spec.resolution_m).astype(int)
    on = (rows >= 0) & (rows < spec.shape[0]) & (cols >= 0) & (cols < spec.shape[1])
    return rows[on], cols[on]


def unmapped_space(scan: Scan, belief: Belief) -> np.ndarray:
    """``(H, W) bool`` within :data:`UNMAPPED_REACH_M` of a return the map does not explain."""
    rows, cols = return_cells(scan, belief.spec)
    hits = np.zeros(belief.spec.shape, dtype=bool)
    hits[rows, cols] = True
    hits &= unexplained(belief)
    if not hits.any():
        return hits
    # Only cells within reach of a hit can be near one: the transform in their window.
    res = belief.spec.resolution_m
    pad = int(math.ceil(UNMAPPED_REACH_M / res)) + 1
    rows, cols = np.nonzero(hits)
    r0, r1 = max(rows.min() - pad, 0), min(rows.max() + pad + 1, hits.shape[0])
    c0, c1 = max(cols.min() - pad, 0), min(cols.max() + pad + 1, hits.shape[1])
    out = np.zeros_like(hits)
    out[r0:r1, c0:c1] = distance_transform_edt(~hits[r0:r1, c0:c1]) * res <= UNMAPPED_REACH_M
    return out


@dataclass(eq=False)
class StockWatch:
    """Watches a stock pose out of view while the robot walks to the box: is it taken?

    The zone is where the box will be: its footprints along the planned pull and at the
    pose, grown by the pull's clearance. It is taken when a known box other than the
    moved one lies in it (detected on the way), or a lidar return lands in it that the map
    does not explain (something unmapped, seen beyond the range boxes are identified at).

    Attributes:
        belief: The robot's map (read at every look: boxes detected on the way count).
        box: The box being moved.
        stock_xy_m: The stock centre [m].
        box_poses: ``(N, 3)`` the box's poses along the planned pull (optional).
        clearance_m: The pull's clearance [m]: the zone is the footprints grown by it.
    """

    belief: Belief
    box: KnownBox
    stock_xy_m: XY
    box_poses: np.ndarray | None = None
    clearance_m: float = PULL_CLEARANCE_M

    def __post_init__(self) -> None:
        spec, size = self.belief.spec, self.box.size_m
        grown = (size[0] + 2 * self.clearance_m, size[1] + 2 * self.clearance_m)
        yaw = stock_yaw_of(self.stock_xy_m)
        poses = [(*self.stock_xy_m, self.box.pose[2] if yaw is None else yaw)]
        if self.box_poses is not None and len(self.box_poses):
            # Every few cm of the pull: the footprints overlap, the sweep is covered.
            step = max(int(round(0.1 / spec.resolution_m)), 1)
            poses += [tuple(p) for p in np.asarray(self.box_poses)[::step]]
        self._zone = np.zeros(spec.shape, dtype=bool)
        for x, y, yaw in poses:
            self._zone |= rasterize_rectangle(spec, (x, y), grown, yaw)
        self._unexplained = self._zone & unexplained(self.belief)

    def taken_by(self, scan: Scan | None = None) -> str | None:
        """What takes the pose (a box's name, an unmapped return of ``scan``), or None."""
        belief = self.belief
        for name in belief.all_except(self.box.name):
            b = belief.boxes[name]
            r0, r1, c0, c1, inside = rectangle_window(belief.spec, b.pose[:2], b.size_m, b.pose[2])
            if (inside & self._zone[r0:r1, c0:c1]).any():
                return name
        if scan is not None:
            rows, cols = return_cells(scan, belief.spec)
            if self._unexplained[rows, cols].any():
                return "an unmapped lidar return"
        return None
