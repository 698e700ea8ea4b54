"""Stock poses with the box turned (issue 13): which yaw a pull must end at, and how a
turned stock pose travels to the removal planners.

A pull ends with the box on its stock pose. By default (no stock yaw) the box may end at
any yaw whose footprint equals the proposed one: its own yaw or turned by 180 degrees,
and for a square box (sides within two cells) by every quarter turn. A box that fits a
recess only sideways (a non-square box into an alcove shallower than robot + standoff +
box) needs a stock pose *with a yaw*: the box turned by +-90 degrees
(:mod:`namo_cli.stock.turned`, a fallback only). Then the pull's goals are the lattice
headings that turn the box onto that yaw, modulo the box's symmetry.

**How the yaw travels.** The episode hands a stock pose to the platform's removal
planner as ``(x, y)`` (``decision.stock.x_m, decision.stock.y_m``). A turned pose's
``x`` is a :class:`TurnedCoord`: a float, equal in value to the cell centre plus
:data:`TURN_KEY_M`, that carries the stock yaw; :func:`stock_yaw_of` reads it back. The
1 um offset keeps a turned pose apart from the own-yaw pose of the same cell wherever
poses are keyed by their float coordinates (the episode's plan cache): a pull planned
to one is never returned for the other. A plain float carries nothing: every pose the
proposers found before (own yaw) is planned exactly as before.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

#: A turned stock pose's x lies this far from its cell centre [m] (module docstring).
TURN_KEY_M = 1e-6


class TurnedCoord(float):
    """A stock pose's x [m] that carries the stock yaw of the box [rad].

    Attributes:
        box_yaw_rad: The box's yaw at the stock pose [rad].
    """

    box_yaw_rad: float

    def __new__(cls, value: float, box_yaw_rad: float) -> TurnedCoord:
        obj = super().__new__(cls, value)
        obj.box_yaw_rad = float(box_yaw_rad)
        return obj

    def __getnewargs__(self) -> tuple[float, float]:  # type: ignore[override]
        return (float(self), self.box_yaw_rad)

    def __deepcopy__(self, memo: dict[int, object]) -> TurnedCoord:
        return self


def turned_xy(xy: Sequence[float], box_yaw_rad: float) -> tuple[float, float]:
    """The stock centre ``xy`` [m] as a turned pose with the box at ``box_yaw_rad`` [rad]."""
    return (TurnedCoord(float(xy[0]) + TURN_KEY_M, box_yaw_rad), float(xy[1]))


def stock_yaw_of(stock_xy_m: Sequence[float]) -> float | None:
    """The stock yaw a pose carries [rad], or None (the box keeps its footprint)."""
    x = stock_xy_m[0]
    return x.box_yaw_rad if isinstance(x, TurnedCoord) else None


def goal_headings(
    n_headings: int,
    square: bool,
    box_yaw_rad: float,
    stock_yaw_rad: float | None = None,
) -> list[int]:
    """Lattice headings (turns ``2 pi k / n_headings`` of robot and box) a pull may end at.

    Args:
        n_headings: Headings of the lattice over a full turn (a multiple of 4).
        square: The box is square (its footprint repeats every quarter turn).
        box_yaw_rad: The box's yaw at the grasp [rad].
        stock_yaw_rad: The box's yaw at the stock pose [rad]; None: its own footprint.

    Returns:
        The headings, ascending; with no stock yaw ``range(0, n, sym)`` exactly.
    """
    sym = n_headings // 4 if square else n_headings // 2
    if stock_yaw_rad is None:
        return list(range(0, n_headings, sym))
    step = 2.0 * math.pi / n_headings
    k0 = int(round((stock_yaw_rad - box_yaw_rad) / step)) % n_headings
    return sorted({(k0 + j) % n_headings for j in range(0, n_headings, sym)})
