"""Driving the differential-drive base among people with the dynamic window (issue 15).

The realistic world (noisy pose estimate, command noise, skid-steer turns) with scripted
encounters: one person walking the length of a corridor towards the robot, or crossing
an open room; and no one at all, where the time must stay close to ``drive_path``'s.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from namo_cli.params import load_params
from namo_cli.people.crowd import Crowd, CrowdConfig
from namo_cli.people.dwa_drive import drive_path_among_people, unicycle_command
from namo_cli.people.pedestrians import Pedestrians
from namo_cli.platforms.tiers import realistic_params
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.scenes.scene import Rect, Scene
from namo_cli.sim.diffdrive import RealisticWorld
from namo_cli.sim.drive import drive_path
from namo_cli.sim.noise import Perception, noise_generators

P = realistic_params(load_params(None))
R = P.realistic
LENGTH_M = 10.0


def _setup(width_m: float, path, starts, waypoints, seed: int = 0, follower: str = "creep"):
    """The realistic world of a ``LENGTH_M`` x ``width_m`` room with scripted people;
    ``follower`` is ``people.realistic_follower`` (creep: the guard creeps)."""
    scene = Scene(
        name="t",
        kind="test",
        width_m=LENGTH_M,
        height_m=width_m,
        start_region=Rect(0.3, 0.3, 1.0, width_m - 0.3),
        goal_region=Rect(9.0, 0.3, 9.7, width_m - 0.3),
    )
    grid = rasterize_scene(scene, P.grid.resolution_m)
    gens = noise_generators(P.seed, scene.name, seed)
    x0, y0 = path[0]
    yaw0 = math.atan2(path[1][1] - y0, path[1][0] - x0)
    world = RealisticWorld.build(scene, P, (x0, y0, yaw0), gens["command"])
    crowd = Crowd.spawn(
        grid.static, grid.spec, np.array(waypoints), CrowdConfig(count=len(starts)),
        np.random.default_rng(0), starts=np.array(starts) if starts else None,
        first_goals=np.ones(len(starts), dtype=int) if starts else None,
    )  # fmt: skip
    params = dataclasses.replace(P.people, realistic_follower=follower)
    people = Pedestrians(crowd, params, R.radius_m, R.accel_mps2, {}).install(world)
    return world, Perception(R, gens), people, grid


def _drive(
    width_m, path, starts, waypoints, *, dwa: bool = True, budget_s: float = 60.0,
    follower: str = "creep", **kwargs,
):  # fmt: skip
    world, perception, people, grid = _setup(width_m, path, starts, waypoints, follower=follower)
    xy = np.array(path, dtype=float)
    if dwa:
        result = drive_path_among_people(
            world, world.base, perception, xy, R, P.sim, people,
            static=grid.static, spec=grid.spec, budget_s=budget_s, **kwargs,
        )  # fmt: skip
    else:
        result = drive_path(
            world, world.base, perception, xy, R, P.sim, budget_s=budget_s, **kwargs
        )
    return result, people, world


def _head_on(width_m: float, **kwargs):
    mid = width_m / 2
    return _drive(
        width_m, [(1.0, mid), (9.2, mid)], [(9.0, mid)], [(9.0, mid), (0.8, mid)], **kwargs
    )


@pytest.mark.parametrize("width_m", [1.4, 1.6])
def test_head_on_in_a_corridor_both_get_through(width_m: float) -> None:
    mid = width_m / 2
    result, people, world = _head_on(width_m)
    with world:
        assert result.reached and result.reason == "reached"
        assert result.time_s < 60.0
        assert math.dist(world.base.pose()[:2], (9.2, mid)) < 2 * P.sim.goal_tolerance_m
        assert people.metrics()["people_contacts"] == 0
        first = people.crowd.trips[0]
        assert first.person == 0 and first.to_waypoint == 1
        assert first.arrived  # the person did not give up: the robot made way


def test_head_on_with_drive_path_alone_deadlocks_unless_it_creeps() -> None:
    # Control for the test above: the guard that never creeps stops the base
    # mid-corridor, the person gives up on the trip and the robot does not arrive within
    # the same 60 s.
    result, people, world = _head_on(1.4, dwa=False, follower="guard")
    with world:
        assert not result.reached
        assert not people.crowd.trips[0].arrived
        assert world.held_s > 30.0
    # The default creeps: it closes in slowly, the person makes room, both get through.
    result, people, world = _head_on(1.4, dwa=False)
    with world:
        assert result.reached and result.time_s < 60.0
        assert people.metrics()["people_contacts"] == 0


def test_monitor_stops_the_robot() -> None:
    result, _, world = _head_on(1.4, monitor=lambda w: w.time_s >= 1.0)
    with world:
        assert result.reason == "monitor" and not result.reached
        assert result.time_s < 2.0


def test_crossing_person_in_an_open_room() -> None:
    result, people, world = _drive(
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
        [(1.0, 1.0), (5.0, 1.0), (5.0, 2.2), (9.0, 2.2)],  # corners: turns in place
    ],
)
def test_no_people_close_to_drive_path(path) -> None:
    times = []
    for dwa in (True, False):
        result, _, world = _drive(3.0, path, [], [(2.0, 1.5), (8.0, 1.5)], dwa=dwa)
        with world:
            assert result.reached
            assert math.dist(result.final_xy, path[-1]) <= P.sim.goal_tolerance_m
            assert abs(world.base.vw[0]) < 0.02  # braked to rest
            times.append(result.time_s)
    assert abs(times[0] - times[1]) < 2.0, times


def test_unicycle_command_turns_in_place_then_drives() -> None:
    # Desired velocity straight left of the heading: turn in place at the rate limit.
    v, w, turning = unicycle_command(np.array([0.0, 0.5]), 0.0, R, False)
    assert v == 0.0 and turning and w == pytest.approx(R.yaw_rate_radps)
    # Nearly aligned: drive at |v| cos e, a small correcting turn, the turn is done.
    v, w, turning = unicycle_command(np.array([0.5, -0.05]), 0.0, R, True)
    assert not turning and 0.45 < v < 0.5 and w < 0.0
    # Standing: nothing.
    assert unicycle_command(np.zeros(2), 1.0, R, True) == (0.0, 0.0, False)
