"""The pull planner's configuration-space obstacles are exact.

:class:`~namo_cli.planning.cspace.FootprintOverlap` answers "does the footprint, centred
here, cover an obstacle cell" with boolean logic on packed rows. It must agree with an
exact integer correlation, with the FFT correlation thresholded at 0.5 that the planner
used before, and (for the clearance) with a thresholded distance transform.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import correlate, distance_transform_edt
from scipy.signal import fftconvolve

from namo_cli.planning.cspace import (
    FootprintOverlap,
    clearance_disc,
    compound_box,
    compound_disc,
    compound_half_px,
    compound_kernel,
    raster_runs,
)


def _exact(obstacles: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Integer correlation, zero beyond the grid, footprint anchored at cell ``K // 2``."""
    counts = correlate(obstacles.astype(np.int64), kernel.astype(np.int64), mode="constant")
    return counts > 0


@pytest.mark.parametrize(
    ("shape", "kernel_shape", "density", "fill"),
    [
        ((241, 241), (85, 85), 0.05, 0.5),  # the 6 m pull window, a large compound footprint
        ((241, 241), (53, 53), 0.2, 0.5),
        ((120, 120), (97, 97), 1.0, 0.5),  # every cell an obstacle
        ((60, 200), (9, 131), 0.01, 1.0),  # runs longer than two words
        ((120, 120), (35, 35), 0.5, 0.5),  # the stock search window
        ((37, 53), (9, 9), 0.3, 0.5),
        ((16, 16), (21, 21), 0.1, 0.5),  # kernel larger than the window
        ((30, 40), (8, 8), 0.3, 0.5),  # even sides
        ((20, 300), (5, 140), 0.05, 0.9),  # wide kernel, wide window
        ((64, 128), (1, 1), 0.5, 1.0),  # a single cell: the window itself
    ],
)
def test_overlaps_equal_an_exact_integer_correlation(
    shape: tuple[int, int], kernel_shape: tuple[int, int], density: float, fill: float
) -> None:
    rng = np.random.default_rng(sum(shape) * 100 + kernel_shape[0])
    obstacles = rng.random(shape) < density
    kernel = rng.random(kernel_shape) < fill
    ours = FootprintOverlap(obstacles).overlaps(kernel)
    assert ours.shape == shape
    assert np.array_equal(ours, _exact(obstacles, kernel))


def test_one_window_many_footprints_of_growing_size() -> None:
    """The dilated rows grow when a wider footprint or a longer run comes."""
    rng = np.random.default_rng(9)
    obstacles = rng.random((100, 130)) < 0.05
    overlap = FootprintOverlap(obstacles)
    for k in (5, 41, 11, 101, 3):
        kernel = rng.random((k, k)) < 0.8
        assert np.array_equal(overlap.overlaps(kernel), _exact(obstacles, kernel))


def test_an_empty_footprint_overlaps_nothing() -> None:
    overlap = FootprintOverlap(np.ones((10, 10), dtype=bool))
    assert not overlap.overlaps(np.zeros((5, 5), dtype=bool)).any()


def test_raster_runs() -> None:
    kernel = np.array([[0, 1, 1, 0, 1], [0, 0, 0, 0, 0], [1, 1, 1, 1, 1]], dtype=bool)
    assert raster_runs(kernel).tolist() == [[0, 1, 2], [0, 4, 4], [2, 0, 4]]


def test_the_compound_footprint_is_disc_or_box_and_its_map_the_fft_one() -> None:
    rng = np.random.default_rng(11)
    local = rng.random((241, 241)) < 0.05
    overlap = FootprintOverlap(local)
    for q in range(8):
        theta = 2.0 * math.pi * q / 8
        offset = (0.55 * math.cos(theta), 0.55 * math.sin(theta))
        half = compound_half_px(offset, (0.6, 0.4), 0.25, 0.025)
        kernel = compound_kernel(offset, (0.6, 0.4), theta, 0.25, 0.025)
        disc = compound_disc(half, 0.25, 0.025)
        box = compound_box(offset, (0.6, 0.4), theta, half, 0.025)
        assert kernel.shape == (2 * half + 1,) * 2
        assert np.array_equal(kernel, disc | box)
        fft = fftconvolve(local.astype(np.float32), kernel[::-1, ::-1].astype(np.float32), "same")
        ours = overlap.overlaps(disc) | overlap.overlaps(box)
        assert np.array_equal(ours, fft > 0.5)
        assert np.array_equal(overlap.overlaps(kernel), ours)


@pytest.mark.parametrize("clearance_m", [0.01, 0.03, 0.05, 0.1, 0.025 * math.sqrt(2)])
def test_the_clearance_is_the_distance_transforms(clearance_m: float) -> None:
    rng = np.random.default_rng(4)
    for _ in range(20):
        local = rng.random((60, 70)) < rng.uniform(0.01, 0.4)
        if not local.any():
            continue
        expected = distance_transform_edt(~local) * 0.025 <= clearance_m
        ours = FootprintOverlap(local).overlaps(clearance_disc(clearance_m, 0.025))
        assert np.array_equal(ours, expected)
