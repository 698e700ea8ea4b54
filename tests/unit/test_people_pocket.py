"""The pocket a robot gives way in (namo_cli/people/pocket.py): off the person's route,
in reach, clear of walls; none in a corridor too narrow to pass anywhere."""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.geometry.grid import GridSpec
from namo_cli.people.local_planner import static_clearance
from namo_cli.people.pocket import (
    can_pass,
    distance_to_polyline,
    find_pocket,
    route_ahead,
)

RES = 0.025
ROBOT_R, PERSON_R, GAP = 0.2, 0.25, 0.15
NEED = ROBOT_R + PERSON_R + GAP


def _free(spec: GridSpec, rects: list[tuple[float, float, float, float]]) -> np.ndarray:
    """``(H, W) bool`` obstacles: everything but the given free rectangles."""
    ys = spec.origin_y_m + (np.arange(spec.shape[0]) + 0.5) * RES
    xs = spec.origin_x_m + (np.arange(spec.shape[1]) + 0.5) * RES
    x, y = np.meshgrid(xs, ys)
    free = np.zeros(spec.shape, dtype=bool)
    for x0, y0, x1, y1 in rects:
        free |= (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    return ~free


def test_route_ahead_starts_at_the_person_and_is_cut_at_its_length() -> None:
    route = route_ahead(np.array([0.0, 0.0]), np.array([[1.0, 0.0], [1.0, 5.0]]), 3.0)
    assert route[0].tolist() == [0.0, 0.0]
    assert route[-1] == pytest.approx([1.0, 2.0])
    assert distance_to_polyline(np.array([[2.0, 1.0], [0.5, 0.0]]), route) == pytest.approx(
        [1.0, 0.0]
    )


def test_in_a_corridor_corner_the_pocket_is_off_the_persons_route() -> None:
    # Scene b's south-east corner: a 1 m corridor along x meets a 1 m one going north.
    spec = GridSpec(shape=(160, 320), resolution_m=RES)
    clear = static_clearance(_free(spec, [(0.0, 0.0, 8.0, 1.0), (7.0, 0.0, 8.0, 4.0)]), spec)
    robot = np.array([7.75, 0.55])
    person = np.array([7.35, 1.15])
    route = route_ahead(person, np.array([[7.35, 0.75], [7.05, 0.65], [0.75, 0.65]]), 3.0)
    assert distance_to_polyline(robot, route)[0] < NEED  # where it stands, it is in the way
    pocket = find_pocket(
        robot, route, person[None], np.array([PERSON_R]), clear, spec, ROBOT_R, GAP,
    )  # fmt: skip
    assert pocket is not None
    assert can_pass(pocket, route, clear, spec, PERSON_R, NEED + 0.05)
    assert not can_pass(robot, route, clear, spec, PERSON_R, NEED + 0.05)
    assert np.hypot(*(pocket - robot)) <= 1.5
    assert 7.0 + ROBOT_R <= pocket[0] <= 8.0 - ROBOT_R + 0.01
    assert pocket[1] <= 0.5  # deeper into the corner


@pytest.mark.parametrize(
    ("width_m", "alcove", "found"), [(1.0, False, False), (1.0, True, True), (2.4, False, False)]
)
def test_in_a_straight_corridor_a_pocket_needs_room_to_pass(
    width_m: float, alcove: bool, found: bool
) -> None:
    # 1 m: robot 0.4 + person 0.5 + the guard's 0.15 do not fit side by side anywhere,
    # unless an alcove opens beside the robot; 2.4 m: the person can pass the robot where
    # it stands, so moving would not help.
    rects = [(0.0, 0.0, 8.0, width_m)] + ([(2.8, 0.0, 3.5, 1.8)] if alcove else [])
    spec = GridSpec(
        shape=(round(max(width_m, 1.8 if alcove else 0.0) / RES), 320), resolution_m=RES
    )
    clear = static_clearance(_free(spec, rects), spec)
    mid = width_m / 2
    person = np.array([3.9, mid])
    route = route_ahead(person, np.array([[0.5, mid]]), 3.0)
    pocket = find_pocket(
        np.array([3.0, mid]), route, person[None], np.array([PERSON_R]), clear, spec, ROBOT_R, GAP
    )
    assert (pocket is not None) == found
    if found:
        assert pocket[1] > width_m  # in the alcove
        assert can_pass(pocket, route, clear, spec, PERSON_R, NEED + 0.05)
