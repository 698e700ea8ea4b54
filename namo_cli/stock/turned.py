"""Stock poses with the box turned by a quarter (issue 13), a fallback only.

A non-square box reaches its stock pose at its own yaw or turned 180 degrees (the pull's
goals, :func:`~namo_cli.planning.turned_pull.goal_headings`). In a 0.9 m corridor robot
+ standoff + box is about 1.05 m long: a box pulled into a 1.0 m alcove goes in only by a
quarter turn, and a 180-degree turn needs about 1.7 m of room. So a stock pose may hold
the box turned by 90 degrees (its footprint then is that of -90 degrees too; the pull
may end at either).

**When.** Only for a non-square box, and only when the known-space search accepts no
pose with the box's own footprint at the same standard of pull (one that keeps its
clearance; then, last, a flush one): the order is
:meth:`namo_cli.stock.known_space.KnownSpaceSearch.propose`'s. A detection whose visible
search finds a pose never gets here; a square box (every paper scene) never does.

**Where.** The known stock space (visible or not: the visible search never tried the
turned footprint), with the turned envelope, off the dilated path, scored as the
search proposer scores, accepted by the detection's way-open test with the turned box
(:func:`turned_acceptance`) and by :class:`~namo_cli.stock.pulled_open.PulledOpen`: the
turned pull can be planned and the way is open from where it really ends.

**Cost.** As any known-space pose: ``unseen`` holds the turned envelope's share out of
view and the stated penalty (0 for a pose wholly in view).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.planning.turned_pull import turned_xy
from namo_cli.stock.proposers import SearchProposer, StockProposal, UnseenStock
from namo_cli.stock.pulled_open import Excluding, PulledOpen
from namo_cli.stock.situation import StockSituation
from namo_cli.stock.way_open import Acceptance, WayOpenTest

XY = tuple[float, float]
#: The turn of a turned stock pose [rad] (a quarter; -90 degrees has the same footprint).
QUARTER_RAD = math.pi / 2.0


def is_square(box_size_m: tuple[float, float], resolution_m: float) -> bool:
    """The box's footprint repeats every quarter turn (sides within two cells, as the
    pull planner's goals take it): a turned pose is one the search already tried."""
    return abs(box_size_m[0] - box_size_m[1]) < 2 * resolution_m


def turned_box(box: KnownBox, turn_rad: float = QUARTER_RAD) -> KnownBox:
    """``box`` at the same centre, turned by ``turn_rad`` [rad]."""
    x, y, yaw = box.pose
    return replace(box, pose=(x, y, yaw + turn_rad))


def turned_acceptance(accept: Acceptance, box: KnownBox) -> Acceptance | None:
    """The detection's acceptance test with ``box`` (turned) put down instead; None when
    ``accept`` is not one this module knows how to turn (no turned fallback then)."""
    if isinstance(accept, Excluding):
        inner = turned_acceptance(accept.accept, box)
        return None if inner is None else Excluding(inner, accept.excluded, accept.radius_m)
    if isinstance(accept, WayOpenTest):
        return WayOpenTest(accept.belief, box, accept.goal_xy_m, accept.drop_off, accept.slack_m)
    return None


def propose_turned(
    search: SearchProposer,
    situation: StockSituation,
    space: np.ndarray,
    belief: Belief,
    box: KnownBox,
    goal_xy_m: XY,
    accept: Acceptance,
    plan_removal: Callable[[KnownBox, XY], Any] | None,
    penalty_s: Callable[[float], float],
    flush_ok: bool = True,
) -> StockProposal | None:
    """The best accepted stock pose with the box turned a quarter, or None.

    Args:
        search: The brute-force search of the known-space fallback.
        situation: The detection's visible situation.
        space: ``(H, W) bool`` the known stock space (clear of walls and known boxes).
        belief: The map the strategies plan with.
        box: The detected box.
        goal_xy_m: The goal [m].
        accept: The way-open test of the detection (with exclusions).
        plan_removal: Plans the removal to a stock centre; without it, no turned pose
            (the pull is the only proof that the box goes in).
        penalty_s: Unseen share -> the stated risk cost [s].
        flush_ok: A pose reached only by a flush pull is accepted (:class:`PulledOpen`).

    Returns:
        The pose, its ``x_m`` carrying the yaw (``yaw_rad`` set, ``unseen`` set), or None.
    """
    turned = turned_box(box)
    test = turned_acceptance(accept, turned)
    if test is None or plan_removal is None:
        return None
    yaw = turned.pose[2]
    known = StockSituation(
        situation.spec,
        space,
        situation.path_dilated,
        turned.pose,
        situation.box_size_m,
        situation.social_cost,
        situation.robot_xy_m,
    )
    pulled = PulledOpen(
        test,
        plan_removal,
        belief,
        turned,
        goal_xy_m,
        carry=lambda xy: turned_xy(xy, yaw),
        flush_ok=flush_ok,
    )
    stock = search.propose(known, pulled)
    if stock is None:
        return None
    envelope = known.envelope_at(situation.spec.world_to_cell(stock.x_m, stock.y_m))
    n = int(envelope.sum())
    share = float((envelope & ~situation.visible).sum()) / n if n else 0.0
    x, y = turned_xy((stock.x_m, stock.y_m), yaw)
    return replace(stock, x_m=x, y_m=y, yaw_rad=yaw, unseen=UnseenStock(share, penalty_s(share)))
