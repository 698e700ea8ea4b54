"""Configuration-space obstacles of a pulled box: where the robot-plus-box footprint,
centred on a cell, overlaps an obstacle.

The pull planner (:mod:`namo_cli.planning.motion`) needs, for one obstacle window, this
map for 32 orientations of the compound footprint (robot disc + box). Each is a
correlation of the window with the footprint, done by FFT:

* the window's spectrum is computed once and the footprints' spectra are cached by the
  footprint's parameters (the same box and grasp give the same footprints for every
  stock pose tried), so a map costs one inverse transform;
* the transform is the smallest that keeps the window's cells free of circular
  aliasing (``window + half the footprint`` per axis, not the full linear size), about
  a fifth less work than a "same"-mode convolution;
* the overlap counts are integers and the float32 transforms' rounding error is orders
  of magnitude below 0.5 (``eps log2(N) |window|_2 |footprint|_2``: below 0.01 even for
  an all-obstacle window), so thresholding at 0.5 gives the exact boolean answer;
  ``tests/unit/test_cspace.py`` holds it to an exact integer correlation.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, MutableMapping

import numpy as np
from scipy import fft as sp_fft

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
    k = 2 * half + 1
    spec = GridSpec(
        (k, k), resolution_m, -(half + 0.5) * resolution_m, -(half + 0.5) * resolution_m
    )
    xs, ys = spec.cell_centres()
    disc = xs**2 + ys**2 <= robot_radius_m**2
    box = rasterize_rectangle(spec, offset_xy_m, box_size_m, box_yaw_rad)
    return disc | box


class FootprintOverlap:
    """One obstacle window, many footprints: the cells where each footprint, centred
    there, covers at least one obstacle cell (cells beyond the window count as free).

    Args:
        obstacles: ``(H, W) bool`` obstacle window.
    """

    def __init__(self, obstacles: np.ndarray) -> None:
        self._window = np.asarray(obstacles, dtype=np.float32)
        self.shape: tuple[int, int] = self._window.shape
        self._spectra: dict[tuple[int, int], np.ndarray] = {}

    def transform_shape(self, kernel_shape: tuple[int, int]) -> tuple[int, int]:
        """The transform size for a ``(K0, K1)`` footprint: per axis the least fast size
        ``N >= H + K - 1 - (K - 1) // 2``, below which the full correlation's tail would
        wrap onto the window's cells."""
        return tuple(
            sp_fft.next_fast_len(n + k - 1 - (k - 1) // 2, True)
            for n, k in zip(self.shape, kernel_shape, strict=True)
        )

    def overlaps(
        self,
        kernel: np.ndarray | None = None,
        *,
        make_kernel=None,
        kernel_shape: tuple[int, int] | None = None,
        key: Hashable | None = None,
        cache: MutableMapping | None = None,
    ) -> np.ndarray:
        """``(H, W) bool``: where the footprint, centred on the cell, overlaps an obstacle.

        Args:
            kernel: ``(K0, K1) bool`` footprint, anchored at cell ``(K0 // 2, K1 // 2)``
                (its middle cell; the planner's footprints have odd sides).
            make_kernel: Instead of ``kernel``: a function that builds it, called only
                when ``cache`` lacks its spectrum (then ``kernel_shape`` and ``key`` are
                needed).
            kernel_shape: The footprint's shape, when it is built lazily.
            key: What determines the footprint (e.g. its parameters); the cache key of
                its spectrum, with the transform size.
            cache: Footprint spectra kept across windows and calls.
        """
        if kernel is not None:
            kernel_shape = kernel.shape
        if kernel_shape is None:
            raise ValueError("give the kernel, or its shape with make_kernel")
        fshape = self.transform_shape(kernel_shape)
        window_spectrum = self._spectra.get(fshape)
        if window_spectrum is None:
            window_spectrum = sp_fft.rfftn(self._window, fshape)
            self._spectra[fshape] = window_spectrum
        cache_key = None if key is None or cache is None else ("footprint", key, fshape)
        kernel_spectrum = None if cache_key is None else cache.get(cache_key)
        if kernel_spectrum is None:
            if kernel is None:
                kernel = make_kernel()
            # Flipped: the correlation is a convolution with the mirrored footprint.
            flipped = np.ascontiguousarray(kernel[::-1, ::-1], dtype=np.float32)
            kernel_spectrum = sp_fft.rfftn(flipped, fshape)
            if cache_key is not None:
                cache[cache_key] = kernel_spectrum
        product = window_spectrum * kernel_spectrum
        full = sp_fft.irfftn(product, fshape)
        # The "same" part of the correlation (as scipy's "same" mode).
        r0, c0 = ((k - 1) // 2 for k in kernel_shape)
        h, w = self.shape
        return full[r0 : r0 + h, c0 : c0 + w] > 0.5
