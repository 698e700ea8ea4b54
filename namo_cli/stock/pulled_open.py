"""Acceptance tests of stock poses out of view (:mod:`namo_cli.stock.known_space`): the
exclusions left by revisits, and the pull that must really keep the way open.

Out of view the way-open test (:class:`~namo_cli.stock.way_open.WayOpenTest`) is not
enough: a pull that turns the box into an alcove ends elsewhere than the grasp offset
predicts, possibly in the alcove behind the box it put down. :class:`PulledOpen` accepts
a pose only when the removal can be planned and the way is open from where its pull
really ends, also with the box put down a few cm off.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from namo_cli.belief import Belief, KnownBox
from namo_cli.stock.way_open import Acceptance, WayOpenTest

XY = tuple[float, float]
#: How far off its stock pose a pulled box may come to rest [m]: measured on the
#: development layouts corridor_alcove_s9_000-059 (53 removals), median 1.9 cm, 90 %
#: 2.2 cm, at most 3.0 cm; a pose out of view keeps the way open with the box this far off.
PUT_DOWN_SLACK_M = 0.03
#: A box put down off its pose may leave the way open only the long way round: the rest
#: of the way with it a few cm off, or with one grid cell more clearance from it, may be
#: at most this much longer than with it exactly at the pose (the issue's 10 %).
#: Measured on borderline layouts: a box 0.3 mm off and turned 0.01 rad left only a path
#: four times as long, which a test of existence alone accepted.
REST_GROWTH_MAX = 1.1


def exclusion_radius_m(box_size_m: tuple[float, float]) -> float:
    """A pose revisited away excludes every pose within this of it [m]: half the box's
    diagonal, so a pose that shares most of its envelope is not tried again."""
    return math.hypot(*box_size_m) / 2.0


@dataclass(eq=False)
class Excluding:
    """``accept``, refusing (untested) every pose within ``radius_m`` of an ``excluded`` one.

    Attributes:
        accept: The test wrapped.
        excluded: ``(N, 2)`` stock centres [m] revisited away.
        radius_m: Radius of an exclusion [m].
    """

    accept: Acceptance
    excluded: np.ndarray
    radius_m: float

    def __call__(self, xy: XY) -> bool:
        pts = self.excluded
        if pts.size and (np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1]) <= self.radius_m).any():
            return False
        return self.accept(xy)


def excluding(accept: Acceptance, excluded: Sequence[XY], radius_m: float) -> Acceptance:
    """``accept``, refusing (untested) every pose within ``radius_m`` of an ``excluded`` one."""
    return Excluding(accept, np.asarray(excluded, dtype=float).reshape(-1, 2), radius_m)


@dataclass(eq=False)
class PulledOpen:
    """``accept(xy)``, the removal there can be planned, and with the box put down at
    ``xy``, or :data:`PUT_DOWN_SLACK_M` off it along either axis, or with one grid cell
    more clearance from it, the planner still finds a path to the goal from where the
    pull really ends, at most :data:`REST_GROWTH_MAX` times as long as with the box at
    ``xy`` (one removal plan per pose that passes ``accept``).

    Attributes:
        accept: The way-open test (with exclusions).
        plan_removal: Stock centre -> the removal plan, or why none exists.
        belief: The map the strategies plan with.
        box: The detected box (its pose's yaw: the box's yaw at the stock pose).
        goal_xy_m: The goal [m].
        carry: Stock centre -> what ``plan_removal`` is given for it (a turned pose:
            :func:`~namo_cli.planning.turned_pull.turned_xy`); the centre itself when None.
        flush_ok: A removal whose only pull is flush (``pull_clearance_m == 0``: it may
            scrape a wall and stick) is accepted.
    """

    accept: Acceptance
    plan_removal: Callable[[KnownBox, XY], Any]
    belief: Belief
    box: KnownBox
    goal_xy_m: XY
    carry: Callable[[XY], XY] | None = None
    flush_ok: bool = True

    def __post_init__(self) -> None:
        self._end: XY = (0.0, 0.0)
        self._from_end = WayOpenTest(self.belief, self.box, self.goal_xy_m, lambda xy: self._end)
        self._wider = WayOpenTest(
            self.belief,
            self.box,
            self.goal_xy_m,
            lambda xy: self._end,
            slack_m=self.belief.spec.resolution_m,
        )

    def __call__(self, xy: XY) -> bool:
        if not self.accept(xy):
            return False
        plan = self.plan_removal(self.box, xy if self.carry is None else self.carry(xy))
        if isinstance(plan, str):
            return False
        if not self.flush_ok and getattr(plan, "pull_clearance_m", None) == 0.0:
            return False
        end = plan.pull.robot_poses[-1]
        self._end = (float(end[0]), float(end[1]))
        # The box ends where physics leaves it, a few cm off: the way must stay open then,
        # and not only the long way round.
        nominal = self._from_end.plan(xy)
        if nominal is None:
            return False
        longest = REST_GROWTH_MAX * nominal.length_m + 1e-9
        d = PUT_DOWN_SLACK_M
        for dx, dy in ((d, 0.0), (-d, 0.0), (0.0, d), (0.0, -d)):
            path = self._from_end.plan((xy[0] + dx, xy[1] + dy))
            if path is None or path.length_m > longest:
                return False
        wider = self._wider.plan(xy)
        return wider is not None and wider.length_m <= longest
