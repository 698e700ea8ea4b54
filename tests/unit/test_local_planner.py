"""The robot's local planner among people: pure 2D kinematics, no pybullet.

The robot integrates the planner's command every control period; people are the social
force crowd. Contacts are steps in which a person's disc overlaps the robot's.
"""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.errors import ParamsError
from namo_cli.geometry.astar import shortest_path
from namo_cli.geometry.grid import GridSpec, rasterize_aabb
from namo_cli.geometry.inflate import inflate
from namo_cli.people.crowd import Crowd, CrowdConfig
from namo_cli.people.local_planner import (
    LocalPlannerConfig,
    local_velocity,
    static_clearance,
)

RES = 0.025
CFG = LocalPlannerConfig()


def _room(width_m: float, height_m: float) -> tuple[GridSpec, np.ndarray]:
    """An empty room with 0.1 m walls."""
    spec = GridSpec.covering(width_m, height_m, RES)
    return spec, ~rasterize_aabb(spec, 0.1, 0.1, width_m - 0.1, height_m - 0.1)


def _path(static: np.ndarray, spec: GridSpec, start, goal) -> np.ndarray:
    free = ~inflate(static, CFG.radius_m, RES)
    path = shortest_path(free, spec.world_to_cell(*start), spec.world_to_cell(*goal), RES)
    assert path is not None
    pts = spec.cells_to_world(path.cells)
    pts[0], pts[-1] = start, goal
    return pts


def _drive(
    static: np.ndarray,
    spec: GridSpec,
    start: tuple[float, float],
    goal: tuple[float, float],
    waypoints: np.ndarray,
    people: list[tuple[tuple[float, float], int]],
    people_react: bool = True,
    planner_sees_people: bool = True,
    duration_s: float = 40.0,
) -> dict:
    """Robot from ``start`` to ``goal`` among scripted people ``(start, first waypoint)``."""
    path = _path(static, spec, start, goal)
    clear = static_clearance(static, spec)
    crowd = Crowd.spawn(
        static,
        spec,
        waypoints,
        CrowdConfig(count=len(people)),
        np.random.default_rng(0),
        starts=np.array([xy for xy, _ in people]),
        first_goals=np.array([g for _, g in people]),
    )
    p, v, index = np.array(start, dtype=float), np.zeros(2), 0
    contacts, min_gap, t, reached = 0, np.inf, 0.0, False
    while t < duration_s:
        seen = slice(None) if planner_sees_people else slice(0, 0)
        cmd = local_velocity(
            p,
            v,
            path,
            clear,
            spec,
            crowd.positions[seen],
            crowd.velocities[seen],
            crowd.radii[seen],
            CFG,
            index,
        )
        index = cmd.path_index
        if cmd.reached:
            reached = True
            break
        v = cmd.velocity_mps
        p = p + v * CFG.control_period_s
        robot = np.array([[*p, CFG.radius_m]])
        if people_react:
            crowd.step(CFG.control_period_s, extra_discs=robot, extra_velocities=v[None])
        else:
            crowd.step(CFG.control_period_s)
        t += CFG.control_period_s
        gaps = np.hypot(*(crowd.positions - p).T) - CFG.radius_m - crowd.radii
        contacts += int((gaps < 0).sum())
        min_gap = min(min_gap, float(gaps.min()))
    arrivals = [trip for trip in crowd.trips if trip.arrived]
    return {
        "reached": reached,
        "time_s": t,
        "contacts": contacts,
        "min_gap_m": min_gap,
        "arrivals": len(arrivals),
    }


# A room 8 x 6 m; the robot crosses it west to east, a person walks south to north
# across its path and back. The person does not react to the robot, so only the
# planner can keep them apart.
CROSS_SPEC, CROSS_STATIC = _room(8.0, 6.0)
CROSS_WAYPOINTS = np.array([[4.0, 0.7], [4.0, 5.3]])


@pytest.mark.parametrize("person_y", [0.7, 1.7])
def test_crossing_person_robot_yields_without_contact(person_y: float) -> None:
    out = _drive(
        CROSS_STATIC,
        CROSS_SPEC,
        (1.0, 3.0),
        (7.0, 3.0),
        CROSS_WAYPOINTS,
        [((4.0, person_y), 1)],
        people_react=False,
    )
    assert out["reached"]
    assert out["contacts"] == 0
    assert out["arrivals"] >= 1
    assert out["time_s"] > 6.0 / CFG.max_speed_mps  # it had to give way


def test_crossing_person_is_a_real_hazard_for_a_blind_robot() -> None:
    # Control for the test above: the same encounter with the planner not told about
    # the person ends in contact.
    out = _drive(
        CROSS_STATIC,
        CROSS_SPEC,
        (1.0, 3.0),
        (7.0, 3.0),
        CROSS_WAYPOINTS,
        [((4.0, 1.7), 1)],
        people_react=False,
        planner_sees_people=False,
    )
    assert out["contacts"] > 0


# A 1.6 m wide, 12 m long corridor; robot and person head for each other's end.
CORRIDOR_SPEC, CORRIDOR_STATIC = _room(12.0, 1.8)
CORRIDOR_WAYPOINTS = np.array([[0.6, 0.9], [11.4, 0.9]])


@pytest.mark.parametrize("person_x", [11.0, 7.0])
def test_head_on_in_corridor_passes_with_margin(person_x: float) -> None:
    out = _drive(
        CORRIDOR_STATIC,
        CORRIDOR_SPEC,
        (1.5, 0.9),
        (10.5, 0.9),
        CORRIDOR_WAYPOINTS,
        [((person_x, 0.9), 0)],
    )
    assert out["reached"]
    assert out["contacts"] == 0
    assert out["arrivals"] >= 1
    assert out["min_gap_m"] >= 0.05


def test_head_on_without_the_planner_only_the_person_avoids() -> None:
    # Control: people alone keep off a blind robot, but only just.
    out = _drive(
        CORRIDOR_STATIC,
        CORRIDOR_SPEC,
        (1.5, 0.9),
        (10.5, 0.9),
        CORRIDOR_WAYPOINTS,
        [((11.0, 0.9), 0)],
        planner_sees_people=False,
    )
    assert out["min_gap_m"] < 0.05


def test_commands_respect_speed_and_acceleration_and_stop_at_goal() -> None:
    spec, static = _room(6.0, 6.0)
    static |= rasterize_aabb(spec, 2.5, 0.0, 2.6, 4.0)  # an L-shaped way round
    path = _path(static, spec, (1.0, 1.0), (4.5, 1.0))
    clear = static_clearance(static, spec)
    none = np.zeros((0, 2))
    p, v, index, speeds, steps = np.array([1.0, 1.0]), np.zeros(2), 0, [], 0
    for steps in range(400):  # noqa: B007
        cmd = local_velocity(p, v, path, clear, spec, none, none, np.zeros(0), CFG, index)
        index = cmd.path_index
        if cmd.reached:
            break
        assert np.hypot(*(cmd.velocity_mps - v)) <= CFG.max_accel_mps2 * 0.1 + 1e-9
        v = cmd.velocity_mps
        speeds.append(float(np.hypot(*v)))
        p = p + v * CFG.control_period_s
        assert clear[spec.world_to_cell(*p)] >= CFG.radius_m - RES
    assert cmd.reached
    assert max(speeds) <= CFG.max_speed_mps + 1e-9
    # Slow enough on arrival to stop inside the tolerance (no overshoot).
    for _ in range(3):
        v = local_velocity(p, v, path, clear, spec, none, none, [], CFG, index).velocity_mps
        p = p + v * CFG.control_period_s
    assert np.hypot(*v) < 1e-9
    assert np.hypot(*(p - path[-1])) < CFG.goal_tolerance_m
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    assert steps * 0.1 < length / CFG.max_speed_mps + 2.0


def test_waits_behind_a_person_standing_in_a_narrow_corridor() -> None:
    spec, static = _room(10.0, 1.1)  # 0.9 m: the robot fits, passing does not
    path = _path(static, spec, (1.0, 0.55), (9.0, 0.55))
    clear = static_clearance(static, spec)
    person = np.array([[5.0, 0.55]])
    p, v, index = np.array([1.0, 0.55]), np.zeros(2), 0
    for _ in range(150):
        cmd = local_velocity(p, v, path, clear, spec, person, np.zeros((1, 2)), [0.25], CFG, index)
        index, v = cmd.path_index, cmd.velocity_mps
        p = p + v * CFG.control_period_s
        assert np.hypot(*(p - person[0])) - 0.5 >= CFG.safety_margin_m - 1e-6
    assert cmd.waiting and not cmd.reached
    assert p[0] > 3.5  # it came up to the person rather than stopping at once


def test_path_behind_a_wall_is_reported_lost() -> None:
    spec, static = _room(6.0, 6.0)
    static |= rasterize_aabb(spec, 0.0, 2.9, 6.0, 3.1)  # a wall across the room
    clear = static_clearance(static, spec)
    path = np.array([[1.0, 4.0], [5.0, 4.0]])
    none = np.zeros((0, 2))
    lost = local_velocity([1.0, 2.0], [0, 0], path, clear, spec, none, none, [], CFG)
    seen = local_velocity([1.0, 3.6], [0, 0], path, clear, spec, none, none, [], CFG)
    assert not lost.path_visible
    assert seen.path_visible


def test_config_rejects_bad_values() -> None:
    with pytest.raises(ParamsError):
        LocalPlannerConfig(max_speed_mps=0.0)
    with pytest.raises(ParamsError):
        LocalPlannerConfig(n_headings=2)
