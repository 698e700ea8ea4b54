"""The stock-region environment ``namo/StockRegion-v0`` (III-B, eq. 1, DESIGN.md section 3).

The candidate stock pose starts at the box's pose and moves ``step_px`` a step, up, left,
right or down (the paper's four actions; up = +y). The observation is the paper's three
local maps around the candidate, channel first, ``(3, 80, 80) uint8`` in {0, 255}:
``M_path`` (0 on the dilated path), ``M_enve`` (the box footprint, centred), ``M_visi``
(255 = visible free). The reward, as DESIGN.md reads eq. (1):

* ``-5`` when the move would put the envelope on an obstacle or unseen space; the move
  is refused and the candidate stays, so it is always a clear pose;
* ``0``, and the episode ends, when both constraints of III-B hold (clear and off the
  dilated path); with ``terminal_social_weight`` ``w`` > 0 and ``w scost``, that success
  step pays ``-w x social cost`` at the final pose instead: a departure from eq. (1) as
  printed (the ``improved`` configuration), without which the pose the box ends on never
  enters the return (``paper`` keeps ``w = 0``; ``w/o scost`` ignores ``w``);
* otherwise ``p_soc(x, y) + p_step``: ``-social cost`` at the new pose (``w scost``; 0
  ``w/o scost``) and ``p_step = -1``.

At most ``N = 30`` steps (``max_episode_steps``). :meth:`StockRegionEnv.action_masks`
(sb3-contrib's MaskablePPO) masks the moves that would be refused and, with
``mask_revisits``, the moves back to a pose visited in the episode, so that a memoryless
deterministic policy cannot cycle. Everything the candidate can reach in ``N`` moves is
cropped once per episode into a :class:`LocalSituation` (two boolean maps, and the "bad"
cell counts under the envelope at every lattice pose, ~0.3 ms), so a step is two slices:
~10 us, numpy only. The RL proposer rolls its policy out on the same object, so training
and use see exactly the same dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numba
import numpy as np
from gymnasium import spaces

from namo_cli.geometry.grid import crop_window
from namo_cli.stock.situation import StockSituation
from namo_cli.stock.situations import SituationBank

#: ``(drow, dcol)`` of the four actions: up (+y), left (-x), right (+x), down (-y).
MOVES: np.ndarray = np.array([[1, 0], [0, -1], [0, 1], [-1, 0]], dtype=np.int64)
ACTION_NAMES: tuple[str, ...] = ("up", "left", "right", "down")
#: Weight of a dilated-path cell in the bad-cell count (above any envelope's area).
_PATH_UNIT = 1 << 16


def _run_bounds(kernel: np.ndarray) -> np.ndarray:
    """``(K', 3) int``: ``(row, first col, last col + 1)`` of each non-empty kernel row.

    A rasterised rectangle is convex, so each of its rows is one run of cells.
    """
    runs = []
    for u, row in enumerate(kernel):
        cols = np.flatnonzero(row)
        if cols.size:
            runs.append((u, int(cols[0]), int(cols[-1]) + 1))
    return np.asarray(runs, dtype=np.int64).reshape(-1, 3)


@numba.njit(cache=True)
def _lattice_hits(visi, path, tops, runs, path_unit):
    """Bad cells under the envelope at every lattice pose, by row prefix sums.

    ``out[i, j]`` = unseen/obstacle cells + ``path_unit`` x dilated-path cells under the
    envelope whose top-left corner is ``(tops[i], tops[j])`` in the crop.
    """
    h, w = visi.shape
    cum = np.zeros((h, w + 1), dtype=np.int32)
    for r in range(h):
        acc = 0
        for x in range(w):
            if not visi[r, x]:
                acc += 1
            if path[r, x]:
                acc += path_unit
            cum[r, x + 1] = acc
    n = tops.shape[0]
    out = np.zeros((n, n), dtype=np.int32)
    for k in range(runs.shape[0]):
        u, c0, c1 = runs[k, 0], runs[k, 1], runs[k, 2]
        for i in range(n):
            r = tops[i] + u
            for j in range(n):
                out[i, j] += cum[r, tops[j] + c1] - cum[r, tops[j] + c0]
    return out


@dataclass(frozen=True, eq=False)
class LocalSituation:
    """A situation cropped to what a candidate within ``N`` moves of the box can see.

    Candidates live on the move lattice: lattice offset ``(a, b)``, ``|a|, |b| <= N``,
    is the pose ``(a step_px, b step_px)`` [px] from the box cell (rows ~ y, cols ~ x).

    Attributes:
        situation: The global situation it was cut from.
        step_px: One move [px].
        max_steps: ``N``, the lattice half-width in moves.
        window_px: Side of the observation [px].
        path_free: ``(S, S) bool`` ``M_path`` around the box (False on the dilated path),
            ``S = 2 (N step + W/2)``.
        visi: ``(S, S) bool`` ``M_visi`` (True = seen free space).
        enve: ``(W, W) bool`` ``M_enve``, centred.
        clear: ``(L, L) bool``, ``L = 2 N + 1``: the envelope at this lattice offset lies
            in visible free space (constraint 1).
        valid: ``(L, L) bool``: clear and off the dilated path (constraints 1 and 2).
        social: ``(L, L) float32`` social cost at each lattice offset, in [0, 1].
    """

    situation: StockSituation
    step_px: int
    max_steps: int
    window_px: int
    path_free: np.ndarray
    visi: np.ndarray
    enve: np.ndarray
    clear: np.ndarray
    valid: np.ndarray
    social: np.ndarray

    @classmethod
    def from_situation(
        cls, situation: StockSituation, step_px: int, max_steps: int, window_px: int
    ) -> LocalSituation:
        """Crop ``situation`` around its box (~0.3 ms).

        Raises:
            ValueError: The box does not fit in half the window.
        """
        half_w = window_px // 2
        reach = step_px * max_steps
        side = 2 * (reach + half_w)
        box = situation.box_cell
        visi = crop_window(situation.visible, box, side, False)
        path = crop_window(situation.path_dilated, box, side, False)
        kernel = situation.envelope_kernel()
        kh = kernel.shape[0] // 2
        if kh + 1 > half_w:
            raise ValueError(f"a {kernel.shape[0]} px box does not fit a {window_px} px window")
        # Both constraints at once: unseen/obstacle cells count 1, path cells _PATH_UNIT.
        lattice = (np.arange(2 * max_steps + 1) - max_steps) * step_px
        tops = reach + half_w - kh + lattice
        hits = _lattice_hits(visi, path, tops, _run_bounds(kernel), _PATH_UNIT)
        m_enve = np.zeros((window_px, window_px), dtype=bool)
        m_enve[half_w - kh : half_w + kh + 1, half_w - kh : half_w + kh + 1] = kernel
        social = crop_window(situation.social_cost, box, 2 * reach + 1, 0.0)[::step_px, ::step_px]
        return cls(
            situation=situation,
            step_px=step_px,
            max_steps=max_steps,
            window_px=window_px,
            path_free=~path,
            visi=visi,
            enve=m_enve,
            clear=hits % _PATH_UNIT == 0,
            valid=hits == 0,
            social=np.ascontiguousarray(social, dtype=np.float32),
        )

    def inside(self, a: int, b: int) -> bool:
        """Whether lattice offset ``(a, b)`` is within ``N`` moves on each axis."""
        return abs(a) <= self.max_steps and abs(b) <= self.max_steps

    def is_clear(self, a: int, b: int) -> bool:
        """Constraint 1 at lattice offset ``(a, b)``; False out of reach."""
        n = self.max_steps
        return self.inside(a, b) and bool(self.clear[a + n, b + n])

    def is_valid(self, a: int, b: int) -> bool:
        """Both constraints at lattice offset ``(a, b)``; False out of reach."""
        n = self.max_steps
        return self.inside(a, b) and bool(self.valid[a + n, b + n])

    def social_at(self, a: int, b: int) -> float:
        """Social cost at lattice offset ``(a, b)`` (0 out of reach)."""
        n = self.max_steps
        return float(self.social[a + n, b + n]) if self.inside(a, b) else 0.0

    def observation(self, a: int, b: int) -> np.ndarray:
        """``(3, W, W) uint8``: ``M_path``, ``M_enve``, ``M_visi`` at lattice offset ``(a, b)``."""
        reach = self.step_px * self.max_steps
        r0, c0 = reach + a * self.step_px, reach + b * self.step_px
        w = self.window_px
        planes = (
            self.path_free[r0 : r0 + w, c0 : c0 + w],
            self.enve,
            self.visi[r0 : r0 + w, c0 : c0 + w],
        )
        return np.stack(planes).view(np.uint8) * np.uint8(255)

    def action_mask(
        self, a: int, b: int, visited: set[tuple[int, int]] | None = None
    ) -> np.ndarray:
        """``(4,) bool``: moves that are not refused (and, given ``visited``, lead to a
        pose not visited yet, unless every clear move does); all True when every move
        is refused."""
        targets = [(a + int(m[0]), b + int(m[1])) for m in MOVES]
        mask = np.array([self.is_clear(*t) for t in targets])
        if not mask.any():
            return np.ones(4, dtype=bool)
        if visited:
            fresh = mask & np.array([t not in visited for t in targets])
            if fresh.any():
                return fresh
        return mask

    def steps_to_valid(self) -> int | None:
        """Fewest moves to a valid pose (exact breadth-first search), or ``None`` beyond N.

        A refused move leaves the candidate in place, so what ``N`` moves reach is what a
        breadth-first search over clear lattice cells reaches in ``N`` levels.
        """
        n = self.max_steps
        if self.valid[n, n]:
            return 0
        reached = np.zeros_like(self.clear)
        reached[n, n] = True
        for depth in range(1, n + 1):
            grown = reached.copy()
            grown[1:] |= reached[:-1]
            grown[:-1] |= reached[1:]
            grown[:, 1:] |= reached[:, :-1]
            grown[:, :-1] |= reached[:, 1:]
            grown &= self.clear
            grown[n, n] = True
            if (grown & self.valid).any():
                return depth
            if np.array_equal(grown, reached):
                return None
            reached = grown
        return None

    def cell(self, a: int, b: int) -> tuple[int, int]:
        """Global ``(row, col)`` of the candidate at lattice offset ``(a, b)``."""
        br, bc = self.situation.box_cell
        return br + a * self.step_px, bc + b * self.step_px


class StockRegionEnv(gym.Env[np.ndarray, np.int64]):
    """Move a stock-region candidate until it is valid (see the module docstring).

    Args:
        bank: Situations to draw from; ``None`` builds a small one from Fig. 5's training
            cases (seed 0).
        social: Reward with the social cost (``w scost``) or without.
        step_px: One action moves the candidate this far [px].
        window_px: Observation side [px].
        max_steps: ``N``; the reach of the crop is ``N x step_px``. The time limit itself
            is the ``TimeLimit`` wrapper ``gymnasium.make`` adds.
        refusal_penalty: Reward of a refused move.
        step_penalty: ``p_step``.
        indices: Situations of ``bank`` to draw from (e.g. the feasible ones); all if None.
        mask_revisits: :meth:`action_masks` also masks moves back to a pose visited in
            this episode (a memoryless deterministic policy cannot cycle then).
        terminal_social_weight: ``w``: with ``social``, the success step pays ``-w x``
            the social cost of the final pose [reward units, i.e. steps]; 0 = eq. (1) as
            printed. Ignored without ``social``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        bank: SituationBank | None = None,
        social: bool = True,
        step_px: int = 2,
        window_px: int = 80,
        max_steps: int = 30,
        refusal_penalty: float = -5.0,
        step_penalty: float = -1.0,
        indices: np.ndarray | None = None,
        mask_revisits: bool = False,
        terminal_social_weight: float = 0.0,
    ) -> None:
        if bank is None:
            from namo_cli.stock.situations import demo_bank

            bank = demo_bank()
        self.bank = bank
        self.social = bool(social)
        self.step_px = int(step_px)
        self.window_px = int(window_px)
        self.max_steps = int(max_steps)
        self.refusal_penalty = float(refusal_penalty)
        self.step_penalty = float(step_penalty)
        self.mask_revisits = bool(mask_revisits)
        if terminal_social_weight < 0:
            raise ValueError(f"terminal_social_weight must be >= 0, got {terminal_social_weight}")
        self.terminal_social_weight = float(terminal_social_weight)
        self.visited: set[tuple[int, int]] = set()
        self.indices = np.arange(len(bank)) if indices is None else np.asarray(indices)
        if self.indices.size == 0:
            raise ValueError("the environment has no situation to draw")
        self.observation_space = spaces.Box(0, 255, (3, window_px, window_px), np.uint8)
        self.action_space = spaces.Discrete(4)
        self.local: LocalSituation | None = None
        #: Lattice offset ``(a, b)`` of the candidate from the box, in moves.
        self.offset = (0, 0)
        self.index = -1

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Draw a situation (``options={"index": k}`` picks bank situation ``k``)."""
        super().reset(seed=seed)
        if options is not None and "index" in options:
            self.index = int(options["index"])
        else:
            self.index = int(self.indices[self.np_random.integers(self.indices.size)])
        self.local = LocalSituation.from_situation(
            self.bank.situation(self.index), self.step_px, self.max_steps, self.window_px
        )
        self.offset = (0, 0)
        self.visited = {(0, 0)}
        return self.local.observation(0, 0), {"index": self.index}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.local is None:
            raise RuntimeError("call reset() before step()")
        local = self.local
        a = self.offset[0] + int(MOVES[int(action), 0])
        b = self.offset[1] + int(MOVES[int(action), 1])
        if not local.is_clear(a, b):
            info = {"refused": True, "valid": False, "offset": self.offset}
            return local.observation(*self.offset), self.refusal_penalty, False, False, info
        self.offset = (a, b)
        self.visited.add(self.offset)
        if local.is_valid(a, b):
            info = {"refused": False, "valid": True, "offset": self.offset}
            return local.observation(a, b), self.success_reward(a, b), True, False, info
        p_soc = -local.social_at(a, b) if self.social else 0.0
        info = {"refused": False, "valid": False, "offset": self.offset}
        return local.observation(a, b), p_soc + self.step_penalty, False, False, info

    def success_reward(self, a: int, b: int) -> float:
        """Reward of the step that reaches the valid pose at lattice offset ``(a, b)``.

        ``-terminal_social_weight x social cost`` there with ``social``, else 0 (eq. 1).
        """
        if not self.social or self.terminal_social_weight == 0.0 or self.local is None:
            return 0.0
        return -self.terminal_social_weight * self.local.social_at(a, b)

    def action_masks(self) -> np.ndarray:
        """``(4,) bool`` moves that are not refused (for sb3-contrib's MaskablePPO);
        with ``mask_revisits``, nor back to a visited pose while another is possible."""
        if self.local is None:
            return np.ones(4, dtype=bool)
        return self.local.action_mask(*self.offset, self.visited if self.mask_revisits else None)
