"""The pull planner's configuration-space obstacles are exact.

:class:`~namo_cli.planning.cspace.FootprintOverlap` thresholds float32 FFT correlations
computed on the smallest alias-free transform; the answer must be the exact boolean
"does the footprint, centred here, cover an obstacle cell", as an integer correlation
gives it, and as the planner's earlier full-size ``fftconvolve(..., "same")`` gave it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import correlate
from scipy.signal import fftconvolve

from namo_cli.planning.cspace import FootprintOverlap, compound_half_px, compound_kernel


def _exact(obstacles: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Integer correlation, zero beyond the grid, footprint anchored at cell ``K // 2``."""
    counts = correlate(obstacles.astype(np.int64), kernel.astype(np.int64), mode="constant")
    return counts > 0


@pytest.mark.parametrize(
    ("shape", "k", "density"),
    [
        ((241, 241), 85, 0.05),  # the 6 m pull window, a large compound footprint
        ((241, 241), 53, 0.2),
        ((241, 241), 97, 1.0),  # every cell an obstacle: the largest counts
        ((120, 120), 35, 0.5),  # the stock search window
        ((37, 53), 9, 0.3),
        ((16, 16), 21, 0.1),  # kernel larger than the window
        ((30, 40), 8, 0.3),  # even sides
    ],
)
def test_overlaps_equal_an_exact_integer_correlation(
    shape: tuple[int, int], k: int, density: float
) -> None:
    rng = np.random.default_rng(sum(shape) * 100 + k)
    obstacles = rng.random(shape) < density
    kernel = rng.random((k, k)) < 0.5
    ours = FootprintOverlap(obstacles).overlaps(kernel)
    assert ours.shape == shape
    assert np.array_equal(ours, _exact(obstacles, kernel))


def test_overlaps_equal_the_planners_former_same_mode_convolution() -> None:
    rng = np.random.default_rng(11)
    local = rng.random((241, 241)) < 0.05
    overlap = FootprintOverlap(local)
    for q in range(8):
        theta = 2.0 * math.pi * q / 8
        offset = (0.55 * math.cos(theta), 0.55 * math.sin(theta))
        kernel = compound_kernel(offset, (0.6, 0.4), theta, 0.25, 0.025)
        assert kernel.shape[0] == 2 * compound_half_px(offset, (0.6, 0.4), 0.25, 0.025) + 1
        hits = fftconvolve(local.astype(np.float32), kernel[::-1, ::-1].astype(np.float32), "same")
        assert np.array_equal(overlap.overlaps(kernel), hits > 0.5)


def test_the_transform_is_smaller_than_same_mode_yet_alias_free() -> None:
    overlap = FootprintOverlap(np.zeros((241, 241), dtype=bool))
    assert overlap.transform_shape((85, 85)) == (288, 288)  # same mode: 241 + 84 = 325
    # An obstacle on the window's last row must not wrap onto its first rows.
    grid = np.zeros((241, 241), dtype=bool)
    grid[-1, 120] = True
    kernel = np.ones((85, 85), dtype=bool)
    hit = FootprintOverlap(grid).overlaps(kernel)
    assert hit[-1, 120] and hit[241 - 43, 120] and not hit[241 - 44, 120]
    assert not hit[:100].any()


def test_a_cached_footprint_is_built_once() -> None:
    rng = np.random.default_rng(3)
    cache: dict = {}
    built: list[int] = []

    def make() -> np.ndarray:
        built.append(1)
        return compound_kernel((0.5, 0.1), (0.4, 0.4), 0.3, 0.25, 0.025)

    side = 2 * compound_half_px((0.5, 0.1), (0.4, 0.4), 0.25, 0.025) + 1
    first = FootprintOverlap(rng.random((241, 241)) < 0.1)
    second = FootprintOverlap(rng.random((241, 241)) < 0.1)
    a = first.overlaps(make_kernel=make, kernel_shape=(side, side), key="k", cache=cache)
    b = second.overlaps(make_kernel=make, kernel_shape=(side, side), key="k", cache=cache)
    assert len(built) == 1
    assert np.array_equal(a, first.overlaps(make()))
    assert np.array_equal(b, second.overlaps(make()))


def test_a_lazy_footprint_needs_its_shape() -> None:
    with pytest.raises(ValueError):
        FootprintOverlap(np.zeros((5, 5), dtype=bool)).overlaps(make_kernel=lambda: None)
