"""The cost network's three masks: centred on the robot, boxes where they are, resolution."""

from __future__ import annotations

import math

import numpy as np
import pytest

from namo_cli.cost.masks import (
    block_factor,
    mask_window,
    masks_fit,
    pack_masks,
    removal_masks,
    unpack_masks,
)
from namo_cli.errors import ParamsError
from namo_cli.geometry.grid import GridSpec
from namo_cli.params import Params

RES = 0.025
SPEC = GridSpec((480, 480), RES)  # 12 m x 12 m
EMPTY = np.zeros(SPEC.shape, dtype=bool)
ROBOT = (6.0, 6.0)


def centroid(mask: np.ndarray) -> tuple[float, float]:
    rows, cols = np.nonzero(mask)
    return float(rows.mean()), float(cols.mean())


def test_defaults_fit_the_worst_case_of_the_docstring() -> None:
    p = Params()
    half_window = p.cost.mask_px * p.cost.mask_resolution_m / 2.0
    half_diag = math.hypot(0.5, 0.5) / 2.0
    reach = p.sensing.detection_range_m + half_diag + 1.5 + half_diag
    assert p.cost.mask_px == 40
    assert half_window >= reach
    assert block_factor(p.grid.resolution_m, p.cost.mask_resolution_m) == 9


def test_robot_is_at_the_centre_of_the_window() -> None:
    # A box on the robot is a blob centred on the window's centre, (19.5, 19.5).
    masks = removal_masks(EMPTY, SPEC, ROBOT, (*ROBOT, 0.0), (0.45, 0.45), ROBOT)
    assert masks.shape == (3, 40, 40) and masks.dtype == bool
    assert centroid(masks[1]) == pytest.approx((19.5, 19.5), abs=1e-9)
    # The window's centre is within half a map cell of the robot, wherever it stands.
    for xy in [(6.01, 5.99), (3.337, 7.912), (6.0124, 6.0)]:
        w = mask_window(SPEC, xy, 40, 0.225)
        cx = w.coarse.origin_x_m + 20 * 0.225
        cy = w.coarse.origin_y_m + 20 * 0.225
        assert abs(cx - xy[0]) <= RES / 2 + 1e-12 and abs(cy - xy[1]) <= RES / 2 + 1e-12


@pytest.mark.parametrize("dx, dy", [(1.0, 0.0), (0.0, -1.8), (-1.35, 0.9), (3.0, 3.0)])
def test_box_and_stock_masks_lie_where_the_boxes_are(dx: float, dy: float) -> None:
    box = (ROBOT[0] + dx, ROBOT[1] + dy, 0.0)
    stock = (ROBOT[0] - dy, ROBOT[1] + dx)  # somewhere else
    masks = removal_masks(EMPTY, SPEC, ROBOT, box, (0.4, 0.4), stock)
    res = 0.225
    for channel, (x, y) in ((1, box[:2]), (2, stock)):
        r, c = centroid(masks[channel])
        assert (c + 0.5) * res - 4.5 == pytest.approx(x - ROBOT[0], abs=res / 2)
        assert (r + 0.5) * res - 4.5 == pytest.approx(y - ROBOT[1], abs=res / 2)
        # 0.4 m over 0.225 m cells: 2 or 3 cells a side, never more
        assert 4 <= masks[channel].sum() <= 9
    assert not masks[0].any()  # nothing static in an empty map


def test_static_mask_pools_thin_walls_and_treats_off_map_as_obstacle() -> None:
    static = EMPTY.copy()
    static[:, 300] = True  # a one-cell (2.5 cm) wall at x = 7.5-7.525 m
    masks = removal_masks(static, SPEC, ROBOT, (*ROBOT, 0.0), (0.4, 0.4), ROBOT)
    wall_cols = np.nonzero(masks[0].any(axis=0))[0]
    assert wall_cols.tolist() == [int((7.5 - (ROBOT[0] - 4.5)) // 0.225)]
    assert masks[0][:, wall_cols[0]].all()
    # Near the map's corner the window reaches off the map: obstacle there.
    corner = removal_masks(EMPTY, SPEC, (1.0, 1.0), (1.5, 1.0, 0.0), (0.4, 0.4), (1.0, 1.6))
    off = int(math.ceil((4.5 - 1.0) / 0.225))
    assert corner[0][:, : off - 1].all() and corner[0][: off - 1, :].all()
    assert not corner[0][off + 1 :, off + 1 :].any()


def test_rotated_small_box_never_vanishes() -> None:
    for yaw in np.linspace(0.0, math.pi / 2, 7):
        for shift in np.linspace(0.0, 0.225, 5):
            box = (ROBOT[0] + 1.0 + shift, ROBOT[1] - 0.5 + shift / 2, float(yaw))
            masks = removal_masks(EMPTY, SPEC, ROBOT, box, (0.3, 0.3), box[:2])
            assert masks[1].any() and (masks[1] == masks[2]).all()


def test_masks_fit_in_the_documented_range_and_not_beyond() -> None:
    size = (0.5, 0.5)
    far = 2.0 + math.hypot(*size) / 2.0  # box centre at the farthest detection
    box = (ROBOT[0] + far, ROBOT[1], 0.0)
    assert masks_fit(SPEC, ROBOT, box, size, (box[0] + 1.5, box[1]))
    assert masks_fit(SPEC, ROBOT, box, size, (box[0] + 1.05, box[1] + 1.05))  # 1.5 m diagonal
    assert not masks_fit(SPEC, ROBOT, box, size, (box[0] + 2.2, box[1]))
    cut = removal_masks(EMPTY, SPEC, ROBOT, box, size, (box[0] + 2.1, box[1]))
    assert 0 < cut[2].sum() < cut[1].sum()  # cut at the window's edge, not dropped


def test_mask_resolution_must_be_a_multiple_of_the_map_resolution() -> None:
    with pytest.raises(ParamsError, match=r"cost\.mask_resolution_m"):
        removal_masks(EMPTY, SPEC, ROBOT, (*ROBOT, 0.0), (0.4, 0.4), ROBOT, 40, 0.23)
    other = removal_masks(EMPTY, SPEC, ROBOT, (*ROBOT, 0.0), (0.4, 0.4), ROBOT, 20, 0.25)
    assert other.shape == (3, 20, 20)


def test_pack_unpack_round_trip() -> None:
    rng = np.random.default_rng(3)
    masks = rng.random((3, 40, 40)) < 0.3
    data = pack_masks(masks)
    assert isinstance(data, bytes) and len(data) == 3 * 40 * 40 // 8
    assert (unpack_masks(data, 40) == masks).all()
