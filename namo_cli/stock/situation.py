"""The stock-region situation: what every proposer sees when a box is detected (III-B).

A situation holds, on the global grid: the lidar-visible free space from the robot
pose (the box's shadow unseen, its own footprint clear), the robot's path dilated by
the robot radius, the box's footprint, and the social cost map. From it come the
paper's local maps ``M_path``, ``M_enve``, ``M_visi`` (80x80 crops around a candidate
pose) and the set of valid stock poses, i.e. translations of the box whose envelope
lies in visible free space and off the dilated path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from namo_cli.geometry.grid import GridSpec, crop_window, rasterize_rectangle
from namo_cli.planning.cspace import FootprintOverlap


@dataclass(frozen=True, eq=False)
class StockSituation:
    """Everything a stock-region proposer may look at.

    Attributes:
        spec: The global grid.
        visible: ``(H, W) bool`` lidar-visible free space (``M_visi`` before cropping).
        path_dilated: ``(H, W) bool`` the path dilated by the robot radius (``M_path``
            is its complement).
        box_pose: Box ``(x [m], y [m], yaw [rad])`` at detection.
        box_size_m: Box sides [m].
        social_cost: ``(H, W) float`` in [0, 1], the social cost map (eq. 2-3).
        robot_xy_m: Robot position at detection [m].
    """

    spec: GridSpec
    visible: np.ndarray
    path_dilated: np.ndarray
    box_pose: tuple[float, float, float]
    box_size_m: tuple[float, float]
    social_cost: np.ndarray
    robot_xy_m: tuple[float, float]

    @property
    def box_cell(self) -> tuple[int, int]:
        """``(row, col)`` of the box centre: the initial candidate pose."""
        return self.spec.world_to_cell(self.box_pose[0], self.box_pose[1])

    def envelope_kernel(self) -> np.ndarray:
        """``(K, K) bool`` box footprint centred on its middle cell (K odd)."""
        res = self.spec.resolution_m
        half = int(np.ceil(np.hypot(*self.box_size_m) / 2.0 / res)) + 1
        k = 2 * half + 1
        local = GridSpec((k, k), res, -(half + 0.5) * res, -(half + 0.5) * res)
        return rasterize_rectangle(local, (0.0, 0.0), self.box_size_m, self.box_pose[2])

    def envelope_at(self, cell: tuple[int, int]) -> np.ndarray:
        """``(H, W) bool`` box footprint translated so its centre is on ``cell``."""
        x, y = self.spec.cell_to_world(*cell)
        return rasterize_rectangle(self.spec, (x, y), self.box_size_m, self.box_pose[2])

    def bad_cells(self) -> np.ndarray:
        """``(H, W) bool``: cells a stock envelope may not cover (unseen, obstacle, path)."""
        return ~self.visible | self.path_dilated

    def valid_centres(self, window_px: int) -> tuple[np.ndarray, np.ndarray]:
        """Every valid stock-pose centre in the window around the box.

        Both constraints of III-B at once: one correlation of the "bad" cells with the
        envelope gives, for every centre, how many bad cells the envelope would cover.

        Args:
            window_px: Side of the search window [px] (80 in the paper).

        Returns:
            ``(rows, cols)`` of the valid centres on the global grid.
        """
        centre = self.box_cell
        bad = crop_window(self.bad_cells(), centre, window_px, True)
        kernel = self.envelope_kernel()
        ok = ~FootprintOverlap(bad).overlaps(kernel)
        # The envelope must stay inside the window too (its cells off-window are unknown).
        half = kernel.shape[0] // 2
        ok[:half, :] = ok[-half:, :] = False
        ok[:, :half] = ok[:, -half:] = False
        rows, cols = np.nonzero(ok)
        top, left = centre[0] - window_px // 2, centre[1] - window_px // 2
        return rows + top, cols + left

    def is_valid(self, cell: tuple[int, int]) -> bool:
        """Whether the envelope centred on ``cell`` satisfies both constraints."""
        kernel = self.envelope_kernel()
        k = kernel.shape[0]
        bad = crop_window(self.visible, cell, k, False) == 0
        bad |= crop_window(self.path_dilated, cell, k, True)
        return not (bad & kernel).any()

    def local_maps(self, cell: tuple[int, int], window_px: int) -> np.ndarray:
        """The policy's observation at candidate ``cell``: ``(3, window_px, window_px) uint8``.

        Channels: ``M_path`` (0 on the dilated path, 1 elsewhere), ``M_enve`` (the box
        footprint, 1 on 0, centred), ``M_visi`` (1 = visible free, 0 = obstacle or
        unseen); off-map cells are 0 in ``M_visi`` and 1 in ``M_path``; scaled to 0/255.
        """
        m_path = ~crop_window(self.path_dilated, cell, window_px, False)
        m_visi = crop_window(self.visible, cell, window_px, False)
        kernel = self.envelope_kernel()
        m_enve = np.zeros((window_px, window_px), dtype=bool)
        k = kernel.shape[0]
        c = window_px // 2
        lo = c - k // 2
        m_enve[max(lo, 0) : lo + k, max(lo, 0) : lo + k] = kernel[max(-lo, 0) :, max(-lo, 0) :]
        return np.stack([m_path, m_enve, m_visi]).astype(np.uint8) * 255
