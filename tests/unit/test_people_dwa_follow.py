"""Following a path among people with the dynamic window, in the pybullet world.

Scripted encounters (issue 15): one person walks the length of a corridor towards the
robot, or crosses an open room. With ``follow_path`` and the motion guard alone the robot
stops in the middle of a 1.2 m corridor and the person cannot pass (the control test);
the dynamic window steps aside and both get through.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from namo_cli.params import load_params
from namo_cli.people.crowd import Crowd, CrowdConfig
from namo_cli.people.dwa_follow import DwaFollowConfig, follow_path_among_people, planner_config
from namo_cli.people.pedestrians import Pedestrians
from namo_cli.scenes.raster import SceneGrid, rasterize_scene
from namo_cli.scenes.scene import Rect, Scene
from namo_cli.sim.follower import follow_path
from namo_cli.sim.world import World

P = load_params(None)
LENGTH_M = 10.0


def _scene(width_m: float, static: tuple[Rect, ...] = ()) -> tuple[Scene, SceneGrid]:
    scene = Scene(
        name="t",
        kind="test",
        width_m=LENGTH_M,
        height_m=width_m,
        start_region=Rect(0.3, 0.3, 1.0, width_m - 0.3),
        goal_region=Rect(9.0, 0.3, 9.7, width_m - 0.3),
        static=static,
    )
    return scene, rasterize_scene(scene, P.grid.resolution_m)


def _run(
    width_m: float,
    path: list[tuple[float, float]],
    starts: list[tuple[float, float]],
    waypoints: list[tuple[float, float]],
    *,
    dwa: bool = True,
    budget_s: float = 40.0,
    **kwargs,
) -> tuple[object, Pedestrians, World]:
    """Robot along ``path`` with people from ``starts`` walking to waypoint 1 first."""
    scene, grid = _scene(width_m, kwargs.pop("static_rects", ()))
    crowd = Crowd.spawn(
        grid.static,
        grid.spec,
        np.array(waypoints),
        CrowdConfig(count=len(starts)),
        np.random.default_rng(0),
        starts=np.array(starts),
        first_goals=np.ones(len(starts), dtype=int),
    )
    world = World.from_scene(scene, P.robot, P.sim, start_pose=(*path[0], 0.0))
    people = Pedestrians(crowd, P.people, P.robot.radius_m, P.robot.accel_mps2, {})
    people.install(world)
    xy = np.array(path)
    static = kwargs.pop("static", grid.static)
    if dwa:
        result = follow_path_among_people(
            world, world.robot, xy, P.robot, P.sim, people,
            static=static, spec=grid.spec, budget_s=budget_s, **kwargs,
        )  # fmt: skip
    else:
        result = follow_path(world, world.robot, xy, P.robot, P.sim, budget_s=budget_s, **kwargs)
    return result, people, world


def _head_on(width_m: float, **kwargs):
    mid = width_m / 2
    return _run(width_m, [(1.0, mid), (9.2, mid)], [(9.0, mid)], [(9.0, mid), (0.8, mid)], **kwargs)


@pytest.mark.parametrize("width_m", [1.2, 1.4])
def test_head_on_in_a_narrow_corridor_both_get_through(width_m: float) -> None:
    xs: list[float] = []

    def record(w: World) -> bool:
        xs.append(w.robot.pose()[0])
        return False

    result, people, world = _head_on(width_m, monitor=record)
    with world:
        assert result.reached and result.reason == "reached"
        # It stepped aside rather than backing off down the corridor in front of the person.
        assert max(np.maximum.accumulate(xs) - xs) < 0.05
        assert result.time_s < 40.0
        assert math.dist(result.final_xy, (9.2, width_m / 2)) <= P.sim.goal_tolerance_m
        assert people.metrics()["people_contacts"] == 0
        first = people.crowd.trips[0]
        assert first.person == 0 and first.to_waypoint == 1
        assert first.arrived  # the person did not give up: the robot made way
        assert first.end_s < 12.0  # 8.2 m at 1.0-1.4 m/s, with a short wait at most


def test_head_on_with_follow_path_alone_deadlocks() -> None:
    # Control for the test above: the guard stops the robot mid-corridor, the person
    # gives up on its trip and the robot never arrives.
    result, people, world = _head_on(1.2, dwa=False)
    with world:
        assert not result.reached
        assert not people.crowd.trips[0].arrived


def test_waiting_for_a_person_is_not_stuck() -> None:
    # The robot stands aside for a few seconds; a 1 s stuck timer must not fire.
    result, _, world = _head_on(1.2, stuck_s=1.0)
    with world:
        assert result.reason == "reached"


def test_crossing_person_in_an_open_room() -> None:
    result, people, world = _run(
        4.0, [(1.0, 2.0), (9.2, 2.0)], [(5.0, 0.5)], [(5.0, 0.5), (5.0, 3.5)]
    )
    with world:
        assert result.reached
        assert people.metrics()["people_contacts"] == 0
        assert people.crowd.trips[0].arrived


@pytest.mark.parametrize(
    "path",
    [
        [(1.0, 1.5), (9.0, 1.5)],  # 8 m straight
        [(1.0, 1.0), (5.0, 1.0), (5.0, 2.2), (9.0, 2.2)],  # long segments with corners
    ],
)
def test_no_people_close_to_follow_path(path: list[tuple[float, float]]) -> None:
    # A crowd of nobody (a person's start is still needed by the helper: count 0).
    times = []
    for dwa in (True, False):
        scene, grid = _scene(3.0)
        crowd = Crowd.spawn(
            grid.static, grid.spec, np.array([[2.0, 1.5], [8.0, 1.5]]), CrowdConfig(count=0),
            np.random.default_rng(0),
        )  # fmt: skip
        with World.from_scene(scene, P.robot, P.sim, start_pose=(*path[0], 0.0)) as world:
            people = Pedestrians(crowd, P.people, P.robot.radius_m, P.robot.accel_mps2, {})
            people.install(world)
            xy = np.array(path)
            if dwa:
                r = follow_path_among_people(
                    world, world.robot, xy, P.robot, P.sim, people,
                    static=grid.static, spec=grid.spec,
                )  # fmt: skip
            else:
                r = follow_path(world, world.robot, xy, P.robot, P.sim)
            assert r.reached
            assert math.dist(r.final_xy, path[-1]) <= P.sim.goal_tolerance_m
            assert math.hypot(*world.robot.velocity()[:2]) < 0.02  # braked to rest
            times.append(r.time_s)
    assert abs(times[0] - times[1]) < 0.5


def test_blocked_by_a_wall_it_does_not_know_is_stuck() -> None:
    # The planner is given an empty map; a wall across the corridor stops the robot.
    _, grid = _scene(1.4, (Rect(5.0, 0.0, 5.2, 1.4),))
    result, _, world = _run(
        1.4, [(1.0, 0.7), (9.2, 0.7)], [(9.0, 0.7)], [(9.0, 0.7), (6.0, 0.7)],
        static=np.zeros_like(grid.static), static_rects=(Rect(5.0, 0.0, 5.2, 1.4),),
    )  # fmt: skip
    with world:
        assert result.reason == "stuck"
        assert result.final_xy[0] < 5.0


def test_monitor_stops_the_robot() -> None:
    result, _, world = _head_on(1.4, monitor=lambda w: w.time_s >= 1.0)
    with world:
        assert result.reason == "monitor" and not result.reached
        assert result.time_s < 2.0


def test_planner_config_follows_the_parameters() -> None:
    cfg = planner_config(P.robot, P.sim, P.people, DwaFollowConfig(control_period_s=0.1))
    assert cfg.radius_m == P.robot.radius_m
    assert cfg.max_speed_mps == P.robot.speed_mps
    assert cfg.max_accel_mps2 == P.robot.accel_mps2
    assert cfg.safety_margin_m > P.people.safety_margin_m
    steps = cfg.control_period_s / P.sim.time_step_s
    assert abs(steps - round(steps)) < 1e-9
