"""Stock-region proposers behind one interface: search and sampling (RL in its own module).

A proposer maps a :class:`StockSituation` to a stock pose for the box centre, or
``None`` when it finds no valid pose (then the removal cost is infinite, III-B).

* ``search``: every valid pose in the window at once (one correlation), the one closest
  to the box; with social cost, the one minimising distance + weight x social cost. The
  paper's performance upper bound (IV-A.2), kept honest: vectorised, not a loop.
* ``sampling``: ``k`` random poses in the window, the best valid one by the same score.

Every proposer takes an optional acceptance test (:mod:`namo_cli.stock.way_open`): with
it, the proposal is the best-scoring pose the test accepts (the way to the goal stays
open with the box put down there), found with at most ``accept_budget.max_checks`` calls
of the test; without it (``accept=None``), exactly the pose it returned before the test
existed, bit for bit (Table I and the benchmarks do not move).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from namo_cli.stock.situation import StockSituation
from namo_cli.stock.way_open import Acceptance, AcceptBudget, first_accepted


@dataclass(frozen=True)
class StockProposal:
    """A proposed stock pose.

    Attributes:
        x_m, y_m: Box centre at the stock pose [m]; for a turned pose ``x_m`` carries
            the yaw to the removal planners (:mod:`namo_cli.planning.turned_pull`).
        move_m: Distance from the box's initial centre [m] (AMD's summand).
        social_cost: Social cost at the stock pose, in [0, 1] (ASC's summand).
        steps: Policy steps taken (RL) or candidates examined (search, sampling).
        checks: Calls of the acceptance test made for this proposal (0 without one).
        fallback: The RL policy's pose was rejected by the acceptance test and this is
            the search proposer's answer instead.
        unseen: The pose lies (partly) out of view, in known free space
            (:mod:`namo_cli.stock.known_space`): its share out of view and the stated
            cost of that; ``None`` for a pose in visible space.
        yaw_rad: The box's yaw at the stock pose [rad] when it is turned (a quarter turn,
            :mod:`namo_cli.stock.turned`); ``None``: its own yaw (the footprint kept).
    """

    x_m: float
    y_m: float
    move_m: float
    social_cost: float
    steps: int
    checks: int = 0
    fallback: bool = False
    unseen: UnseenStock | None = None
    yaw_rad: float | None = None


@dataclass(frozen=True)
class UnseenStock:
    """What is known of a stock pose out of view (:mod:`namo_cli.stock.known_space`).

    Attributes:
        share: Share of the box's envelope at the pose outside the visible stock space
            (seen and clear) at the decision, in (0, 1].
        penalty_s: The expected time the risk of an unseen movable there costs [s].
    """

    share: float
    penalty_s: float


class StockProposer(Protocol):
    """Anything that proposes a stock pose."""

    name: str

    def propose(
        self, situation: StockSituation, accept: Acceptance | None = None
    ) -> StockProposal | None:
        """The stock pose for this situation (one ``accept`` accepts, when given), or
        ``None``."""
        ...


def _proposal(
    situation: StockSituation, row: int, col: int, steps: int, checks: int = 0
) -> StockProposal:
    x, y = situation.spec.cell_to_world(row, col)
    move = float(np.hypot(x - situation.box_pose[0], y - situation.box_pose[1]))
    return StockProposal(x, y, move, float(situation.social_cost[row, col]), steps, checks)


def _best(
    situation: StockSituation,
    rows: np.ndarray,
    cols: np.ndarray,
    social_weight_m: float,
    accept: Acceptance | None,
    budget: AcceptBudget,
) -> tuple[int | None, int]:
    """Index of the best candidate (accepted, when a test is given) and the checks made."""
    scores = _score(situation, rows, cols, social_weight_m)
    if accept is None:
        return int(np.argmin(scores)), 0
    return first_accepted(situation.spec, rows, cols, scores, accept, budget)


def _score(
    situation: StockSituation, rows: np.ndarray, cols: np.ndarray, social_weight_m: float
) -> np.ndarray:
    """Distance to the box [m] + weight [m] x social cost: lower is better."""
    br, bc = situation.box_cell
    dist = np.hypot(rows - br, cols - bc) * situation.spec.resolution_m
    if social_weight_m > 0:
        dist = dist + social_weight_m * situation.social_cost[rows, cols]
    return dist


@dataclass(frozen=True)
class SearchProposer:
    """Brute-force search over every valid pose in a window around the box.

    Attributes:
        window_px: Side of the searched window [px].
        social_weight_m: Metres of displacement one unit of social cost is worth; 0
            disables the social cost (``w/o scost``).
        accept_budget: Checks of an acceptance test per proposal, and the skip distance.
    """

    window_px: int = 120
    social_weight_m: float = 0.0
    accept_budget: AcceptBudget = field(default_factory=AcceptBudget)

    @property
    def name(self) -> str:
        return "search_scost" if self.social_weight_m > 0 else "search_noscost"

    def propose(
        self, situation: StockSituation, accept: Acceptance | None = None
    ) -> StockProposal | None:
        rows, cols = situation.valid_centres(self.window_px)
        if rows.size == 0:
            return None
        best, checks = _best(
            situation, rows, cols, self.social_weight_m, accept, self.accept_budget
        )
        if best is None:
            return None
        return _proposal(situation, int(rows[best]), int(cols[best]), int(rows.size), checks)


@dataclass(frozen=True)
class SamplingProposer:
    """``k`` uniformly random candidate poses in the window; the best valid one.

    Attributes:
        n_samples: Candidates drawn per proposal.
        window_px: Side of the sampled window [px].
        social_weight_m: As for :class:`SearchProposer`.
        seed: Seed of the proposer's own generator (one stream per proposer).
        accept_budget: As for :class:`SearchProposer`, over the valid samples (the
            draws are the same with or without a test).
    """

    n_samples: int = 50
    window_px: int = 120
    social_weight_m: float = 0.0
    seed: int = 0
    accept_budget: AcceptBudget = field(default_factory=AcceptBudget)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_rng", np.random.default_rng(self.seed))

    @property
    def name(self) -> str:
        return "sampling_scost" if self.social_weight_m > 0 else "sampling_noscost"

    def propose(
        self, situation: StockSituation, accept: Acceptance | None = None
    ) -> StockProposal | None:
        rng: np.random.Generator = self._rng  # type: ignore[attr-defined]
        br, bc = situation.box_cell
        half = self.window_px // 2
        rows = br + rng.integers(-half, half, size=self.n_samples)
        cols = bc + rng.integers(-half, half, size=self.n_samples)
        h, w = situation.spec.shape
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        rows, cols = rows[inside], cols[inside]
        valid = np.array(
            [situation.is_valid((int(r), int(c))) for r, c in zip(rows, cols, strict=True)],
            dtype=bool,
        )
        if not valid.any():
            return None
        rows, cols = rows[valid], cols[valid]
        best, checks = _best(
            situation, rows, cols, self.social_weight_m, accept, self.accept_budget
        )
        if best is None:
            return None
        return _proposal(situation, int(rows[best]), int(cols[best]), self.n_samples, checks)
