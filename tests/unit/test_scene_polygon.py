"""Polygon geometry for movables and walls: checks, the tightest rectangle, rasterisation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from namo_cli.errors import SceneError
from namo_cli.geometry.grid import GridSpec
from namo_cli.scenes import polygon as poly
from namo_cli.scenes.raster import box_mask, box_mask_at, rasterize_scene, validate_scene
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.scenes.walls import WallConfig, rectangles_of, walls_to_static

L_SHAPE = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2]], dtype=float)


def rotated_rect(cx: float, cy: float, sx: float, sy: float, yaw: float) -> np.ndarray:
    return MovableBox("r", cx, cy, sx, sy, yaw).corners()


@pytest.mark.parametrize(
    ("ring", "fault"),
    [
        ([[0, 0], [1, 0]], "at least 3 vertices"),
        ([[0, 0], [1, 0], [1, 0], [0, 1]], "a vertex is repeated"),
        ([[0, 0], [1, 1], [1, 0], [0, 1]], "two edges cross"),
        ([[0, 0], [1, 0], [2, 0]], "zero area"),  # flat
        ([[0, 0], [2, 0], [2, 2], [1, 0.0], [0, 2]], "two edges cross"),  # touches itself
    ],
)
def test_faults_of_non_simple_polygons(ring: list[list[float]], fault: str) -> None:
    assert fault in (poly.polygon_fault(poly.as_ring(ring)) or "")


def test_a_simple_concave_polygon_has_no_fault() -> None:
    assert poly.polygon_fault(L_SHAPE) is None
    assert poly.polygon_fault(L_SHAPE[::-1]) is None
    assert poly.signed_area(L_SHAPE) == pytest.approx(4.0)
    assert poly.polygon_centroid(L_SHAPE) == pytest.approx((1.25, 0.75))
    assert not poly.is_convex(L_SHAPE)


def test_min_area_rectangle_finds_a_rotated_rectangle() -> None:
    corners = rotated_rect(2.0, 1.0, 0.6, 0.3, 0.4)
    cx, cy, sx, sy, yaw = poly.min_area_rectangle(corners)
    assert (cx, cy, sx, sy, yaw) == pytest.approx((2.0, 1.0, 0.6, 0.3, 0.4))
    assert poly.as_rectangle(corners) == pytest.approx((2.0, 1.0, 0.6, 0.3, 0.4))
    assert poly.as_rectangle(L_SHAPE) is None
    # An axis-aligned square gets yaw 0 (not 90 degrees).
    assert poly.min_area_rectangle(rotated_rect(0, 0, 1, 1, 0))[4] == 0.0


@settings(max_examples=30, deadline=None)
@given(
    st.floats(0.2, 1.5),
    st.floats(0.2, 1.5),
    st.floats(-math.pi, math.pi),
)
def test_polygon_boxes_keep_their_vertices(sx: float, sy: float, yaw: float) -> None:
    tri = np.array([[0.0, 0.0], [sx, 0.0], [0.3 * sx, sy]])
    tri = poly.from_frame(tri, 1.0, 2.0, yaw)
    box = MovableBox.from_polygon("t", tri)
    assert box.is_polygon
    got = box.footprint()
    # Same vertex set (the outline runs counter-clockwise; the triangle may be reordered).
    assert sorted(map(tuple, np.round(got, 9))) == sorted(map(tuple, np.round(tri, 9)))
    # The box's rectangle holds the polygon.
    local = poly.to_frame(got, box.x_m, box.y_m, box.yaw_rad)
    assert (np.abs(local[:, 0]) <= box.size_x_m / 2 + 1e-9).all()
    assert (np.abs(local[:, 1]) <= box.size_y_m / 2 + 1e-9).all()


def test_a_rectangle_given_as_a_polygon_becomes_a_rectangle_box() -> None:
    box = MovableBox.from_polygon("r", rotated_rect(2.0, 1.0, 0.4, 0.3, 0.25))
    assert not box.is_polygon
    assert (box.x_m, box.y_m, box.size_x_m, box.size_y_m, box.yaw_rad) == pytest.approx(
        (2.0, 1.0, 0.4, 0.3, 0.25)
    )
    kept = MovableBox.from_polygon(
        "r", rotated_rect(2.0, 1.0, 0.4, 0.3, 0.25), keep_rectangles=True
    )
    assert kept.is_polygon


def test_a_self_crossing_polygon_box_is_refused() -> None:
    with pytest.raises(SceneError, match="two edges cross"):
        MovableBox.from_polygon("x", [[0, 0], [1, 1], [1, 0], [0, 1]])


def test_rasterised_polygon_matches_its_area_and_moves_with_its_pose() -> None:
    spec = GridSpec((200, 200), 0.025)
    box = MovableBox.from_polygon("L", L_SHAPE * 0.5 + 1.0)  # 2 m^2 * 0.25 = 1 m^2
    mask = box_mask(spec, box)
    assert mask.sum() * 0.025**2 == pytest.approx(1.0, rel=0.03)
    # The notch of the L (x 1.5..2.5, y 1.5..2.0) stays free.
    assert not mask[spec.world_to_cell(2.0, 1.8)]
    assert mask[spec.world_to_cell(1.2, 1.8)]
    moved = box_mask_at(spec, box, box.x_m + 0.5, box.y_m, box.yaw_rad)
    np.testing.assert_array_equal(moved[:, 20:], mask[:, :-20])
    turned = box_mask_at(spec, box, box.x_m, box.y_m, box.yaw_rad + math.pi / 2)
    assert turned.sum() == pytest.approx(mask.sum(), rel=0.02)


def test_rectangles_rasterise_exactly_as_before() -> None:
    spec = GridSpec((80, 120), 0.025)
    box = MovableBox("b", 1.5, 1.0, 0.4, 0.3, 0.3)
    from namo_cli.geometry.grid import rasterize_rectangle

    np.testing.assert_array_equal(
        box_mask(spec, box), rasterize_rectangle(spec, (1.5, 1.0), (0.4, 0.3), 0.3)
    )


def test_triangulation_and_convex_pieces_tile_the_polygon() -> None:
    from namo_cli.sim.shapes import convex_pieces

    tris = poly.triangulate(L_SHAPE)
    assert tris.shape == (4, 3)
    assert sum(poly.signed_area(L_SHAPE[t]) for t in tris) == pytest.approx(4.0)
    pieces = convex_pieces(L_SHAPE)
    assert len(pieces) == 2
    assert all(poly.is_convex(p) and poly.signed_area(p) > 0 for p in pieces)
    assert sum(poly.signed_area(p) for p in pieces) == pytest.approx(4.0)
    square = rotated_rect(0, 0, 1, 1, 0.3)
    assert len(convex_pieces(square)) == 1


def test_rectilinear_walls_become_exact_rectangles_and_keep_their_holes() -> None:
    outer = np.array([[0, 0], [4, 0], [4, 3], [0, 3]], dtype=float)
    hole = np.array([[1, 1], [3, 1], [3, 2], [1, 2]], dtype=float)
    rects = rectangles_of([outer, hole])
    assert sum(r.size[0] * r.size[1] for r in rects) == pytest.approx(12.0 - 2.0)
    assert not any(r.intersects(Rect(1.01, 1.01, 2.99, 1.99)) for r in rects)
    spec = GridSpec((120, 160), 0.025)
    static, image = walls_to_static([[L_SHAPE]], spec, WallConfig())
    assert image is None and sum(r.size[0] * r.size[1] for r in static) == pytest.approx(4.0)


def test_slanted_walls_go_to_an_image_without_gaps() -> None:
    spec = GridSpec((120, 160), 0.025)
    thin = np.array([[0.5, 0.5], [3.5, 2.5], [3.5, 2.51], [0.5, 0.51]])  # 1 cm thick
    static, image = walls_to_static([[thin]], spec, WallConfig())
    assert static == [] and image is not None
    # Along the wall, every column between the ends is blocked: no gap to slip through.
    cols = np.nonzero(image.any(axis=0))[0]
    assert cols.min() <= 21 and cols.max() >= 139
    assert len(cols) == cols.max() - cols.min() + 1


def test_overlapping_boxes_are_refused() -> None:
    scene = Scene(
        "two",
        "custom",
        4.0,
        3.0,
        Rect(0.2, 0.2, 0.8, 0.8),
        Rect(3.0, 2.0, 3.6, 2.6),
        boxes=(MovableBox("a", 2.0, 1.5, 0.4, 0.4), MovableBox("b", 2.2, 1.5, 0.4, 0.4)),
    )
    with pytest.raises(SceneError, match="boxes 'a' and 'b' overlap"):
        validate_scene(scene, 0.25, 0.025)
    touching = Scene(
        "two",
        "custom",
        4.0,
        3.0,
        Rect(0.2, 0.2, 0.8, 0.8),
        Rect(3.0, 2.0, 3.6, 2.6),
        boxes=(MovableBox("a", 2.0, 1.5, 0.4, 0.4), MovableBox("b", 2.4, 1.5, 0.4, 0.4)),
    )
    validate_scene(touching, 0.25, 0.025)
    assert rasterize_scene(touching, 0.025).boxes_union.sum() > 0
