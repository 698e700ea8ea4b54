"""Configuration-space obstacles of a pulled box: where the robot-plus-box footprint,
centred on a cell, overlaps an obstacle.

The pull planner (:mod:`namo_cli.planning.motion`) needs, for one obstacle window, this
map for 32 orientations of the compound footprint (robot disc + box). It is boolean
logic on 64-column words, exact by construction (no floating point, unlike the FFT
correlation thresholded at 0.5 that it replaced, and 3-5x faster):

* each window row is packed into bits and dilated once per run length: bit ``x`` of
  length ``L`` says "an obstacle among cells ``x .. x + L - 1``";
* a footprint is its runs of cells, row by row (:func:`raster_runs`); its overlap map is,
  per run and output row, one shifted OR of the dilated row the run reaches;
* the compound footprint is a disc and a box, so its map is the OR of theirs: the
  disc's is computed once for the 32 turns, and the box's runs are cached by the
  footprint's parameters (the same box and grasp recur for every stock pose tried).

``tests/unit/test_cspace.py`` holds the maps to an exact integer correlation and to the
FFT correlation the planner used before.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from namo_cli.geometry.grid import GridSpec, rasterize_rectangle


def compound_half_px(
    offset_xy_m: tuple[float, float],
    box_size_m: tuple[float, float],
    robot_radius_m: float,
    resolution_m: float,
) -> int:
    """Half side [px] of :func:`compound_kernel` (its side is ``2 half + 1``): the
    footprint's reach from the robot's centre, plus a cell. The same for every turn of
    the box about the robot."""
    reach = math.hypot(*offset_xy_m) + math.hypot(*box_size_m) / 2.0
    return int(math.ceil(max(reach, robot_radius_m) / resolution_m)) + 1


def _compound_grid(half: int, resolution_m: float) -> GridSpec:
    k = 2 * half + 1
    return GridSpec(
        (k, k), resolution_m, -(half + 0.5) * resolution_m, -(half + 0.5) * resolution_m
    )


def compound_disc(half: int, robot_radius_m: float, resolution_m: float) -> np.ndarray:
    """The robot disc of :func:`compound_kernel`: ``(2 half + 1,) * 2 bool``."""
    xs, ys = _compound_grid(half, resolution_m).cell_centres()
    return xs**2 + ys**2 <= robot_radius_m**2


def compound_box(
    offset_xy_m: tuple[float, float],
    box_size_m: tuple[float, float],
    box_yaw_rad: float,
    half: int,
    resolution_m: float,
) -> np.ndarray:
    """The box of :func:`compound_kernel`: ``(2 half + 1,) * 2 bool``."""
    spec = _compound_grid(half, resolution_m)
    return rasterize_rectangle(spec, offset_xy_m, box_size_m, box_yaw_rad)


def clearance_disc(clearance_m: float, resolution_m: float) -> np.ndarray:
    """``(K, K) bool`` offsets within ``clearance_m`` [m] of the centre cell: an obstacle
    map's overlap with it is the cells within that distance of an obstacle, as a
    Euclidean distance transform thresholded at it gives them (same float test)."""
    half = int(math.floor(clearance_m / resolution_m)) + 1
    i = np.arange(-half, half + 1, dtype=np.float64)
    return np.sqrt(i[:, None] ** 2 + i[None, :] ** 2) * resolution_m <= clearance_m


def compound_kernel(
    offset_xy_m: tuple[float, float],
    box_size_m: tuple[float, float],
    box_yaw_rad: float,
    robot_radius_m: float,
    resolution_m: float,
) -> np.ndarray:
    """Footprint of robot disc + box, centred on the robot: ``(K, K) bool``, K odd.

    Args:
        offset_xy_m: Box centre minus robot centre, in the world frame [m].
        box_size_m: Box sides ``(along its x, along its y)`` [m].
        box_yaw_rad: Box yaw in the world frame [rad].
        robot_radius_m: Robot disc radius [m].
        resolution_m: Cell side [m/px].
    """
    half = compound_half_px(offset_xy_m, box_size_m, robot_radius_m, resolution_m)
    disc = compound_disc(half, robot_radius_m, resolution_m)
    return disc | compound_box(offset_xy_m, box_size_m, box_yaw_rad, half, resolution_m)


def raster_runs(kernel: np.ndarray) -> np.ndarray:
    """``(R, 3) int64`` rows ``(row, first col, last col)``: the runs of True cells of a
    ``(K0, K1) bool`` raster, row by row."""
    k = np.asarray(kernel, dtype=bool)
    padded = np.zeros((k.shape[0], k.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = k
    edges = np.diff(padded, axis=1)
    rows, starts = np.nonzero(edges == 1)
    _, ends = np.nonzero(edges == -1)
    return np.stack([rows, starts, ends - 1], axis=1).astype(np.int64)


@numba.njit(cache=True)
def _pack_rows(window, pad, n_words):
    h, w = window.shape
    bits = np.zeros((h, n_words), dtype=np.uint64)
    for r in range(h):
        for c in range(w):
            if window[r, c]:
                x = c + pad
                bits[r, x >> 6] |= np.uint64(1) << np.uint64(x & 63)
    return bits


@numba.njit(cache=True)
def _run_dilations(bits, max_len):
    """``(max_len + 1, H, n_words)``: bit x of length L is set when any of bits
    ``x .. x + L - 1`` of the row is (L = 0 unused)."""
    n_len = max_len + 1
    h, n_words = bits.shape
    out = np.zeros((n_len, h, n_words), dtype=np.uint64)
    if max_len >= 1:
        out[1] = bits
    for length in range(2, n_len):
        shift = length - 1
        skip = shift >> 6
        off = np.uint64(shift & 63)
        back = np.uint64(64 - (shift & 63))
        for r in range(h):
            for wd in range(n_words - skip):
                v = bits[r, wd + skip] >> off
                if off and wd + skip + 1 < n_words:
                    v |= bits[r, wd + skip + 1] << back
                out[length, r, wd] = out[length - 1, r, wd] | v
            for wd in range(n_words - skip, n_words):
                out[length, r, wd] = out[length - 1, r, wd]
    return out


@numba.njit(cache=True)
def _overlap_runs(dilated, runs, anchor_r, anchor_c, pad, h, w):
    out_words = (w + 63) >> 6
    n_words = dilated.shape[2]
    hit = np.zeros((h, out_words), dtype=np.uint64)
    for k in range(runs.shape[0]):
        i, a, b = runs[k, 0], runs[k, 1], runs[k, 2]
        length = b - a + 1
        start = a - anchor_c + pad
        first = start >> 6
        off = np.uint64(start & 63)
        back = np.uint64(64 - (start & 63))
        r_lo = max(0, anchor_r - i)
        r_hi = min(h, h + anchor_r - i)
        for r in range(r_lo, r_hi):
            rho = r + i - anchor_r
            for wd in range(out_words):
                word = first + wd
                v = dilated[length, rho, word] >> off
                if off and word + 1 < n_words:
                    v |= dilated[length, rho, word + 1] << back
                hit[r, wd] |= v
    out = np.empty((h, w), dtype=np.bool_)
    one = np.uint64(1)
    for r in range(h):
        for wd in range(out_words):
            v = hit[r, wd]
            top = min(64, w - 64 * wd)
            for t in range(top):
                out[r, 64 * wd + t] = (v >> np.uint64(t)) & one
    return out


class FootprintOverlap:
    """One obstacle window, many footprints: the cells where each footprint, centred
    there, covers at least one obstacle cell (cells beyond the window count as free).

    Exact boolean logic on 64-column words: each window row is packed into bits and
    dilated once per run length ("any obstacle among the next L cells"); a footprint is
    its runs of cells, row by row, so its overlap map is one shifted OR of a dilated row
    per run and output row. The planner's footprints are a disc and a box: the disc's
    map is shared by the 32 turns of the box (:func:`plan_pull` ORs the two).

    Args:
        obstacles: ``(H, W) bool`` obstacle window.
    """

    def __init__(self, obstacles: np.ndarray) -> None:
        self._window = np.ascontiguousarray(obstacles, dtype=np.bool_)
        self.shape: tuple[int, int] = self._window.shape
        self._pad = self._width = 0
        self._dilated: np.ndarray | None = None

    def _dilations(self, pad: int, width: int, max_len: int) -> np.ndarray:
        """The dilated rows for footprints up to ``width`` cells wide, anchored up to
        ``pad`` cells from their left edge, with runs up to ``max_len`` cells."""
        have = 0 if self._dilated is None else self._dilated.shape[0] - 1
        if max_len > have or pad > self._pad or width > self._width:
            pad, width, max_len = max(pad, self._pad), max(width, self._width), max(max_len, have)
            # Bits: the pad, the window, the footprint's width and a word of reads.
            n_words = (pad + self.shape[1] + width + 64) // 64 + 1
            bits = _pack_rows(self._window, pad, n_words)
            self._dilated, self._pad, self._width = _run_dilations(bits, max_len), pad, width
        return self._dilated

    def overlaps_runs(self, runs: np.ndarray, anchor: tuple[int, int], width: int) -> np.ndarray:
        """``(H, W) bool`` overlap map of a footprint ``width`` cells wide given as
        :func:`raster_runs`, anchored at cell ``anchor`` of its raster."""
        h, w = self.shape
        if len(runs) == 0:
            return np.zeros((h, w), dtype=bool)
        longest = int((runs[:, 2] - runs[:, 1]).max()) + 1
        dilated = self._dilations(max(int(anchor[1]), 0), int(width), longest)
        return _overlap_runs(dilated, runs, int(anchor[0]), int(anchor[1]), self._pad, h, w)

    def overlaps(self, kernel: np.ndarray) -> np.ndarray:
        """``(H, W) bool``: where the footprint, centred on the cell, overlaps an obstacle.

        Args:
            kernel: ``(K0, K1) bool`` footprint, anchored at cell ``(K0 // 2, K1 // 2)``
                (its middle cell; the planner's footprints have odd sides).
        """
        k0, k1 = np.shape(kernel)
        return self.overlaps_runs(raster_runs(kernel), (k0 // 2, k1 // 2), k1)
