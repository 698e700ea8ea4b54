"""People in the robot's world: the motion guard keeps every contact at zero, the world
saves and restores the crowd, the lidar sees people, and with no one walking nothing
changes. Scripted encounters (one person, fixed start and goal) on tiny scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from namo_cli.geometry.grid import rasterize_rectangle
from namo_cli.params import load_params, with_overrides
from namo_cli.people.crowd import Crowd, CrowdConfig
from namo_cli.people.pedestrians import Pedestrians, _stopping_speed, attach_pedestrians
from namo_cli.platforms.simple import SimplePlatform
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.sim.follower import follow_path
from namo_cli.sim.lidar import PERSON_HIT, scan
from namo_cli.sim.world import World

P = load_params(None)


def _room(width_m: float, length_m: float = 10.0, boxes: tuple[MovableBox, ...] = ()) -> Scene:
    return Scene(
        name="people_test",
        kind="test",
        width_m=length_m,
        height_m=width_m,
        start_region=Rect(0.3, 0.3, 1.0, width_m - 0.3),
        goal_region=Rect(length_m - 1.0, 0.3, length_m - 0.3, width_m - 0.3),
        boxes=boxes,
    )


def _walk(
    scene: Scene,
    person_from: tuple[float, float],
    person_to: tuple[float, float],
    robot_from: tuple[float, float],
    robot_to: tuple[float, float],
    budget_s: float = 60.0,
) -> tuple[str, float, float, Pedestrians]:
    """One person walking between two points, the robot following a straight path."""
    grid = rasterize_scene(scene, P.grid.resolution_m)
    crowd = Crowd.spawn(
        grid.static,
        grid.spec,
        np.array([person_from, person_to]),
        CrowdConfig(count=1),
        np.random.default_rng(0),
        starts=np.array([person_from]),
        first_goals=np.array([1]),
    )
    with World.from_scene(scene, P.robot, P.sim, start_pose=(*robot_from, 0.0)) as world:
        people = Pedestrians(crowd, P.people, P.robot.radius_m, P.robot.accel_mps2, {})
        people.install(world)
        assert world.robot is not None
        path = np.array([robot_from, robot_to])
        result = follow_path(world, world.robot, path, P.robot, P.sim, budget_s=budget_s)
        return result.reason, world.time_s, world.held_s, people


def test_a_person_crossing_the_path_makes_the_robot_wait_without_contact() -> None:
    # The person walks back and forth across the robot's line (y = 2) at x = 5.
    reason, t, held, people = _walk(_room(4.0), (5.0, 0.5), (5.0, 3.5), (1.0, 2.0), (9.2, 2.0))
    m = people.metrics()
    assert reason == "reached"
    assert m["people_contacts"] == 0
    assert m["people_min_gap_m"] > 0.0
    assert held > 0.0  # the guard did act: the encounter happened
    assert t < 8.2 / P.robot.speed_mps + 10.0


def test_head_on_in_a_corridor_the_person_passes_and_no_one_touches() -> None:
    w = 1.6
    reason, t, held, people = _walk(
        _room(w), (9.0, w / 2 + 0.07), (0.8, w / 2 - 0.05), (1.0, w / 2), (9.2, w / 2)
    )
    assert reason == "reached"
    assert people.metrics()["people_contacts"] == 0
    trips = people.crowd.trips
    assert trips and trips[0].arrived  # the person got through, not round
    assert held > 0.0  # the robot gave way
    assert t < 30.0


def test_stopping_speed_lets_the_robot_stop_at_the_margin() -> None:
    moving = np.array([[0.0, 0.0, 0.25]])
    people, radii = np.array([[2.0, 0.0]]), np.array([0.25])
    cap = _stopping_speed(moving, people, radii, 1.0, 0.0, 0.15, 1.0)
    # travel left = 2 - 0.25 - 0.25 - 0.15 = 1.35 m; v = sqrt(2 a d)
    assert cap == pytest.approx(math.sqrt(2.0 * 1.35))
    assert _stopping_speed(moving, people, radii, -1.0, 0.0, 0.15, 1.0) == math.inf  # away
    assert _stopping_speed(moving, people, radii, 0.0, 1.0, 0.15, 1.0) == math.inf  # aside
    near = np.array([[0.5, 0.0]])
    assert _stopping_speed(moving, near, radii, 1.0, 0.0, 0.15, 1.0) == 0.0


def test_the_world_restores_its_people_and_replays_the_same_walk() -> None:
    scene = _room(4.0)
    grid = rasterize_scene(scene, P.grid.resolution_m)
    crowd = Crowd.spawn(
        grid.static, grid.spec, np.array([[5.0, 0.5], [5.0, 3.5]]), CrowdConfig(count=2),
        np.random.default_rng(3),
    )  # fmt: skip
    with World.from_scene(scene, P.robot, P.sim, start_pose=(1.0, 2.0, 0.0)) as world:
        people = Pedestrians(crowd, P.people, P.robot.radius_m, P.robot.accel_mps2, {})
        people.install(world)
        start = people.crowd.positions
        snap = world.save_state()
        world.step(120)
        first = people.crowd.positions
        moved = not np.allclose(first, start)
        world.restore_state(snap)
        world.step(120)
        assert moved
        assert np.array_equal(people.crowd.positions, first)
        world.discard_state(snap)


def test_the_lidar_sees_a_person_and_never_takes_one_for_a_box() -> None:
    box = MovableBox("b", 7.0, 2.0, 0.4, 0.4)
    scene = _room(4.0, boxes=(box,))
    grid = rasterize_scene(scene, P.grid.resolution_m)
    crowd = Crowd.spawn(
        grid.static, grid.spec, np.array([[3.0, 2.0], [3.0, 3.5]]), CrowdConfig(count=1),
        np.random.default_rng(0), starts=np.array([[3.0, 2.0]]), first_goals=np.array([1]),
    )  # fmt: skip
    with World.from_scene(scene, P.robot, P.sim, start_pose=(1.0, 2.0, 0.0)) as world:
        Pedestrians(
            crowd, P.people, P.robot.radius_m, P.robot.accel_mps2, {"b": (0.4, 0.4)}
        ).install(world)
        sc = scan(world, (1.0, 2.0, 0.0), P.sensing)
        east = int(np.argmin(np.abs(sc.angles_rad)))
        assert sc.hit_body[east] == PERSON_HIT
        assert sc.ranges_m[east] == pytest.approx(3.0 - 1.0 - 0.25, abs=1e-6)
        assert not sc.hit[east]


def test_level_none_attaches_no_one() -> None:
    scene = _room(4.0)
    grid = rasterize_scene(scene, P.grid.resolution_m)
    with World.from_scene(scene, P.robot, P.sim, start_pose=(1.0, 2.0, 0.0)) as world:
        got = attach_pedestrians(
            world, scene, grid, P.people, 0.25, 1.0, (1.0, 2.0), np.random.default_rng(0)
        )
        assert got is None and world.companion is None
        assert world.robot is not None and world.robot.motion_guard is None
    busy = with_overrides(P, ["people.level=busy"]).people
    assert busy.count(40.0) == 4 and busy.count(1.0) == busy.min_count


def _standing(starts: list[tuple[float, float]]) -> Pedestrians:
    """People standing at ``starts`` in a 4 m room (all headed for (3, 3.5)), and a guard
    for a robot of radius 0.25 m braking at 1 m/s^2; set ``_moving`` to place the robot."""
    scene = _room(4.0)
    grid = rasterize_scene(scene, P.grid.resolution_m)
    waypoints = np.array([*starts, (3.0, 3.5)])
    crowd = Crowd.spawn(
        grid.static, grid.spec, waypoints, CrowdConfig(count=len(starts)),
        np.random.default_rng(0), starts=np.array(starts),
        first_goals=np.full(len(starts), len(starts)),
    )  # fmt: skip
    return Pedestrians(crowd, P.people, 0.25, 1.0, {})


def test_a_robot_kept_waiting_backs_away_from_the_person() -> None:
    people = _standing([(2.0, 2.0)])
    people.s.moving = np.array([[1.4, 2.0, 0.25]])  # the robot, 0.1 m short of the person
    waited = [people.guard(0.5, 0.0, 0.0)]
    for t in np.arange(0.5, P.people.yield_after_s + 1.0, 0.5):
        people.s.now_s = float(t)
        waited.append(people.guard(0.5, 0.0, 0.0))
    assert waited[0] == (0.0, 0.0, 0.0)  # first it stops
    vx, vy, _ = waited[-1]
    assert vx == pytest.approx(-P.people.yield_speed_mps) and abs(vy) < 1e-9  # then backs off
    assert people.metrics()["people_yields"] == 1
    assert people.guard(-0.5, 0.0, 0.0) == (-0.5, 0.0, 0.0)  # moving away is never cut


def test_backing_away_never_backs_into_someone_behind() -> None:
    people = _standing([(2.0, 2.0), (0.85, 2.0)])
    # The robot between them: 0.1 m short of the one ahead, 0.1 m from the one behind.
    people.s.moving = np.array([[1.4, 2.0, 0.25]])
    for t in np.arange(0.0, P.people.yield_after_s + 1.0, 0.5):
        people.s.now_s = float(t)
        out = people.guard(0.5, 0.0, 0.0)
    assert out == (0.0, 0.0, 0.0)  # it would back away, but someone is behind: it stands


def test_flush_against_a_wall_a_command_that_would_slide_towards_a_person_is_cut() -> None:
    # Scene b, busy, seed 87 (before the slide was checked): the robot flush against the
    # wall below it (normal +y), a person above and a little to the left, inside the
    # margin; a command down-left, away from the person, slides left along the wall,
    # towards them: each restart gained ~0.5 mm, until they touched.
    people = _standing([(1.864, 2.498)])
    people.s.moving = np.array([[1.9, 2.0, 0.25]])
    people.s.walls = [(0.0, 1.0)]
    assert people.guard(-0.03, -0.013, 0.0) == (0.0, 0.0, 0.0)
    # Along the wall away from the person, and with no wall, nothing is cut.
    assert people.guard(0.03, -0.013, 0.0) == (0.03, -0.013, 0.0)
    people.s.walls = []
    assert people.guard(-0.03, -0.013, 0.0) == (-0.03, -0.013, 0.0)


@pytest.mark.parametrize("gap_m", [0.12, 0.04])
def test_the_differential_drive_creeps_up_to_the_creep_margin_and_no_closer(gap_m) -> None:
    people = _standing([(2.0, 2.0)])
    people.s.moving = np.array([[2.0 - 0.5 - gap_m, 2.0, 0.25]])  # ``gap_m`` short of them
    assert people.guard(0.5, 0.0, 0.0) == (0.0, 0.0, 0.0)  # holonomic: it stops
    people.creep_mps = P.people.creep_speed_mps  # what install() sets on a differential drive
    vx, vy, _ = people.guard(0.5, 0.0, 0.0)
    if gap_m > P.people.creep_margin_m:  # inside the margin, outside the creep margin: creeps
        assert 0.0 < vx <= P.people.creep_speed_mps + 1e-12 and vy == 0.0
    else:
        assert (vx, vy) == (0.0, 0.0)
    assert people.guard(0.0, 0.5, 0.0) == (0.0, 0.5, 0.0)  # sideways: never cut


def test_a_restored_world_re_routes_its_people_as_a_fresh_one_does() -> None:
    """A branch that ran past several map checks, restored, then a box moved: the people
    re-route at once, exactly as in a world that never ran the branch (the oracle's
    branches with people depend on it)."""
    box = MovableBox("box1", 8.5, 3.5, 0.4, 0.4)
    scene = _room(4.0, boxes=(box,))
    grid = rasterize_scene(scene, P.grid.resolution_m)

    def walk(detour_steps: int) -> np.ndarray:
        crowd = Crowd.spawn(
            grid.static, grid.spec, np.array([[2.0, 2.0], [9.0, 2.0]]), CrowdConfig(count=1),
            np.random.default_rng(0), starts=np.array([[2.0, 2.0]]), first_goals=np.array([1]),
        )  # fmt: skip
        with World.from_scene(scene, P.robot, P.sim, start_pose=(0.5, 3.5, 0.0)) as world:
            people = Pedestrians(
                crowd, P.people, P.robot.radius_m, P.robot.accel_mps2,
                {"box1": (0.4, 0.4)}, static=grid.static,
            )  # fmt: skip
            people.install(world)
            snap = world.save_state()
            world.step(detour_steps)
            world.restore_state(snap)
            world.place_box("box1", 5.0, 2.0, 0.0)  # into the person's way
            world.step(240)
            world.discard_state(snap)
            return people.crowd.positions

    assert np.array_equal(walk(600), walk(0))


def test_people_re_route_when_a_box_closes_their_way() -> None:
    scene = _room(4.0)
    grid = rasterize_scene(scene, P.grid.resolution_m)
    crowd = Crowd.spawn(
        grid.static, grid.spec, np.array([[1.0, 2.0], [9.0, 2.0]]), CrowdConfig(count=1),
        np.random.default_rng(0), starts=np.array([[1.0, 2.0]]), first_goals=np.array([1]),
    )  # fmt: skip
    straight = crowd.route(0)
    assert np.allclose(straight[:, 1], 2.0, atol=0.05)  # across the open room
    wall = grid.static.copy()
    wall |= rasterize_rectangle(grid.spec, (5.0, 1.5), (0.4, 3.0))  # from the floor to y = 3
    crowd.set_map(wall)
    assert crowd.route(0)[:, 1].max() > 3.0  # round the end of the new wall
    closed = wall | rasterize_rectangle(grid.spec, (5.0, 3.5), (0.4, 1.0))
    crowd.set_map(closed)  # no way through: the old map stays
    assert crowd.route(0)[:, 1].max() > 3.0


@pytest.mark.parametrize(
    ("tier", "follower", "creeps"),
    [("realistic", "creep", True), ("realistic", "guard", False), ("simple", "creep", False)],
)
def test_only_the_differential_drive_creeps_and_only_when_asked(tier, follower, creeps) -> None:
    from namo_cli.platforms.tiers import tier_spec
    from namo_cli.scenes.registry import resolve_scene

    params = with_overrides(P, ["people.level=busy", f"people.realistic_follower={follower}"])
    spec = tier_spec(tier)
    params = spec.effective_params(params)
    scene = resolve_scene("b")
    grid = rasterize_scene(scene, params.grid.resolution_m)
    start = scene.start_region.center
    with spec.build(scene, params, start, 0, False) as platform:
        people = attach_pedestrians(
            platform.world, scene, grid, params.people, params.robot.radius_m,
            params.robot.accel_mps2, start, np.random.default_rng(0),
        )  # fmt: skip
        assert people is not None
        assert people.creep_mps == (params.people.creep_speed_mps if creeps else 0.0)


@pytest.mark.parametrize(("level", "replans"), [("none", 0), ("busy", P.people.stuck_replans)])
def test_the_simple_platform_re_plans_only_when_people_can_leave_it_stuck(level, replans) -> None:
    params = with_overrides(P, [f"people.level={level}"])
    platform = SimplePlatform.build(_room(2.0), params, (1.0, 1.0), 0)
    with platform.world:
        assert platform.recovery.max_replans == replans
        assert platform.recovery.redecide_misplaced
