"""Boxes in view count: the decision costs complete plans, not one step.

Eq. (4)-(5) of the paper time a detour, or a removal and the rest of the way, as if the
box at hand were the only one. The robot's map (:class:`~namo_cli.belief.Belief`) holds
every movable the lidar has seen, and a box not yet decided about stays out of the plan
(the robot meets it when it blocks the way). So a detour that runs into the next box in
view was costed as free, and `ours` took it, then had to remove that box as well.

Here either option's path to the goal (the detour; the rest after the removal) is
checked against the boxes in view that it would touch (:func:`boxes_on_path`), and
charged the better of two complete plans (:func:`path_with_boxes_s`):

* **around them**: the path re-planned with those boxes as obstacles too (repeated while
  the new path touches further boxes in view), at the platform's traverse time;
* **through them**: the path as planned, plus one removal per box it touches, each
  costed at ``removal_each_s``: the removal time predicted for the box at hand (the only
  removal the estimator has been asked about; a box met later has its own stock space,
  which is unknown now). Without a prediction (no stock pose for the box at hand), this
  plan is not an option.

A path that touches no box in view costs what it did: on the paper's layouts, where the
next box is out of sight at the first decision or off both paths, nothing changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from namo_cli.belief import Belief
from namo_cli.geometry.astar import GridPath

#: Re-plans around boxes in view at most this many times (each adds the boxes the new
#: path touches).
MAX_REPLANS = 4


@dataclass(frozen=True)
class PathCost:
    """A path's time to the goal with the boxes in view on it counted.

    Attributes:
        time_s: The better complete plan's time [s].
        plain_s: The path's own time, boxes in view ignored [s].
        boxes: Names of the boxes in view the path as planned touches.
        plan: ``"plain"`` (touches none), ``"around"`` or ``"through"``.
    """

    time_s: float
    plain_s: float
    boxes: tuple[str, ...]
    plan: str


def boxes_on_path(belief: Belief, path: GridPath, exclude: set[str]) -> list[str]:
    """Boxes in view, not yet decided about and not in ``exclude``, that following
    ``path`` would touch (exact geometry, the bare radius)."""
    return [
        name
        for name in belief.undecided()
        if name not in exclude and belief.path_blocked_by(name, path.cells)
    ]


def path_with_boxes_s(
    belief: Belief,
    path: GridPath,
    start_xy_m: tuple[float, float],
    goal_xy_m: tuple[float, float],
    time_along_s: Callable[[GridPath], float],
    removal_each_s: float,
    obstacles: set[str],
) -> PathCost:
    """The time of ``path`` to the goal with the boxes in view on it counted.

    Args:
        belief: The map ``path`` was planned on.
        path: The option's path from ``start_xy_m`` to the goal.
        start_xy_m: Where the path starts [m] (the robot; the drop-off after a removal).
        goal_xy_m: The goal [m].
        time_along_s: The platform's time to follow a path [s].
        removal_each_s: What one more removal costs [s]; ``inf`` when unknown.
        obstacles: The boxes ``path`` was planned around (the decided ones, and the box
            at hand for a detour): never counted, and obstacles of every re-plan.

    Returns:
        The cost; ``time_s`` is ``min(around, through)``, or the plain time when the
        path touches no box in view.
    """
    plain_s = time_along_s(path)
    hit = boxes_on_path(belief, path, obstacles)
    if not hit:
        return PathCost(plain_s, plain_s, (), "plain")
    through_s = plain_s + len(hit) * removal_each_s
    around_s = math.inf
    avoid = set(obstacles) | set(hit)
    for _ in range(MAX_REPLANS):
        around = belief.plan(start_xy_m, goal_xy_m, boxes=avoid)
        if around is None:
            break
        more = boxes_on_path(belief, around, avoid)
        if not more:
            around_s = time_along_s(around)
            break
        avoid |= set(more)
    if math.isfinite(around_s) and around_s <= through_s:
        return PathCost(around_s, plain_s, tuple(hit), "around")
    if math.isfinite(through_s):
        return PathCost(through_s, plain_s, tuple(hit), "through")
    # Neither complete plan can be costed: keep the path's own time (what eq. (4) says).
    return PathCost(plain_s, plain_s, tuple(hit), "plain")
