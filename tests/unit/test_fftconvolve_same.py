"""``fftconvolve_same`` is scipy.signal's ``fftconvolve(..., "same")``, bit for bit.

The pull planner's configuration-space obstacles (and the stock proposer's valid
centres) are thresholded correlations; the replacement exists only to avoid importing
``scipy.signal`` at start-up, so it must not move a single bit of any result.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import fftconvolve

from namo_cli.planning.motion import _cspace, compound_kernel, fftconvolve_same


def _same(a: np.ndarray, b: np.ndarray) -> None:
    ours, theirs = fftconvolve_same(a, b), fftconvolve(a, b, "same")
    assert ours.dtype == theirs.dtype
    assert ours.shape == theirs.shape
    assert np.array_equal(ours, theirs)


@pytest.mark.parametrize(
    ("shape", "k"),
    [
        ((241, 241), 83),  # the pull planner's 6 m window, a large compound footprint
        ((241, 241), 41),
        ((120, 120), 35),  # the stock search window
        ((81, 81), 25),
        ((37, 53), 9),
        ((16, 16), 21),  # kernel larger than the image
    ],
)
def test_binary_grids_match_scipy_exactly(shape: tuple[int, int], k: int) -> None:
    rng = np.random.default_rng(sum(shape) * 100 + k)
    obstacles = (rng.random(shape) < 0.2).astype(np.float32)
    kernel = (rng.random((k, k)) < 0.5).astype(np.float32)[::-1, ::-1]
    _same(obstacles, kernel)


def test_random_real_inputs_match_scipy_exactly() -> None:
    rng = np.random.default_rng(7)
    for _ in range(40):
        h, w = (int(v) for v in rng.integers(1, 90, size=2))
        kh, kw = (int(v) for v in rng.integers(1, 40, size=2))
        dtype = np.float32 if rng.random() < 0.5 else np.float64
        a = rng.standard_normal((h, w)).astype(dtype)
        b = rng.standard_normal((kh, kw)).astype(dtype)
        _same(a, b)


def test_integer_and_broadcast_edge_cases_match_scipy() -> None:
    rng = np.random.default_rng(3)
    _same(rng.integers(0, 3, (20, 30)), rng.integers(0, 3, (5, 5)))  # promoted to float64
    _same(rng.random((1, 30)), rng.random((1, 7)))  # a length-1 axis is not transformed
    _same(rng.random((1, 1)), rng.random((1, 1)))
    _same(rng.random(50), rng.random(9))


def test_the_pull_planners_cspace_is_unchanged() -> None:
    rng = np.random.default_rng(11)
    local = rng.random((241, 241)) < 0.05
    for q in range(8):
        theta = 2.0 * math.pi * q / 8
        offset = (0.55 * math.cos(theta), 0.55 * math.sin(theta))
        kernel = compound_kernel(offset, (0.6, 0.4), theta, 0.25, 0.025)
        hits = fftconvolve(local.astype(np.float32), kernel[::-1, ::-1].astype(np.float32), "same")
        assert np.array_equal(_cspace(local, kernel), hits > 0.5)


def test_the_check_can_fail() -> None:
    """A different algorithm (direct float64 sums) differs in the last bits."""
    rng = np.random.default_rng(5)
    a = rng.standard_normal((30, 30)).astype(np.float32)
    b = rng.standard_normal((7, 7)).astype(np.float32)
    direct = fftconvolve(a.astype(np.float64), b.astype(np.float64), "same").astype(np.float32)
    assert not np.array_equal(fftconvolve_same(a, b), direct)


def test_mismatched_dimensions_are_refused() -> None:
    with pytest.raises(ValueError):
        fftconvolve_same(np.ones((3, 3)), np.ones(3))


def test_one_window_many_kernels_is_each_convolution_bit_for_bit() -> None:
    """The pull planner convolves one window with 32 footprints through one
    :class:`SameConvolver` (the window's spectrum once): each result is scipy's."""
    from namo_cli.planning.motion import SameConvolver

    rng = np.random.default_rng(7)
    window = (rng.random((241, 241)) < 0.1).astype(np.float32)
    convolver = SameConvolver(window)
    for k in (61, 61, 61, 45):
        kernel = (rng.random((k, k)) < 0.5).astype(np.float32)[::-1, ::-1]
        assert np.array_equal(convolver.same(kernel), fftconvolve(window, kernel, "same"))
