"""Pedestrians: waypoints from a grid, the social force crowd, delays. Pure 2D, no pybullet."""

from __future__ import annotations

import numpy as np
import pytest

from namo_cli.errors import ParamsError, SceneError
from namo_cli.geometry.grid import GridSpec, rasterize_aabb
from namo_cli.people.crowd import Crowd, CrowdConfig, box_discs, surface_gaps
from namo_cli.people.waypoints import WaypointConfig, find_waypoints

RES = 0.025


def _two_rooms() -> tuple[GridSpec, np.ndarray]:
    """8 x 4 m: two rooms split at x = 4 by a wall with a 1 m door at y 1.5-2.5."""
    spec = GridSpec.covering(8.0, 4.0, RES)
    static = ~rasterize_aabb(spec, 0.1, 0.1, 7.9, 3.9)
    static |= rasterize_aabb(spec, 3.95, 0.0, 4.05, 1.5)
    static |= rasterize_aabb(spec, 3.95, 2.5, 4.05, 4.0)
    return spec, static


def _corridor(width_m: float, length_m: float = 10.0) -> tuple[GridSpec, np.ndarray]:
    spec = GridSpec.covering(length_m, width_m + 0.2, RES)
    return spec, ~rasterize_aabb(spec, 0.1, 0.1, length_m - 0.1, width_m + 0.1)


def _exact_clearance(static: np.ndarray, spec: GridSpec, points: np.ndarray) -> np.ndarray:
    """Distance [m] from each point to the nearest obstacle cell centre (brute force)."""
    walls = spec.cells_to_world(np.argwhere(static))
    d = np.hypot(points[:, None, 0] - walls[None, :, 0], points[:, None, 1] - walls[None, :, 1])
    return d.min(axis=1)


# ---------------------------------------------------------------------- waypoints


def test_waypoints_find_the_door_and_have_room() -> None:
    spec, static = _two_rooms()
    wp = find_waypoints(static, spec, WaypointConfig(), np.random.default_rng(0))
    doors = wp.xy[[k == "door" for k in wp.kind]]
    assert len(doors) >= 1
    assert np.min(np.hypot(doors[:, 0] - 4.0, doors[:, 1] - 2.0)) < 0.3
    assert "end" in wp.kind  # each room's inner end
    assert np.all(wp.clearance_m >= 0.25)
    assert np.all(_exact_clearance(static, spec, wp.xy) >= 0.25)
    d = np.hypot(wp.xy[:, None, 0] - wp.xy[None, :, 0], wp.xy[:, None, 1] - wp.xy[None, :, 1])
    assert np.all(d[~np.eye(len(wp), dtype=bool)] >= WaypointConfig().min_separation_m)


def test_waypoints_of_a_corridor_are_its_ends() -> None:
    spec, static = _corridor(1.6)
    wp = find_waypoints(static, spec, WaypointConfig(), np.random.default_rng(0))
    assert sorted(wp.kind) == ["end", "end"]
    assert np.allclose(sorted(wp.xy[:, 0]), [0.9, 9.1], atol=0.15)
    assert np.allclose(wp.xy[:, 1], 0.9, atol=0.05)


def test_waypoints_subsample_and_top_up() -> None:
    spec, static = _two_rooms()
    full = find_waypoints(static, spec, WaypointConfig(), np.random.default_rng(0))
    assert len(full) > 2
    cfg = WaypointConfig(max_count=2)
    picks = [find_waypoints(static, spec, cfg, np.random.default_rng(s)).xy for s in range(6)]
    assert all(len(p) == 2 for p in picks)
    again = find_waypoints(static, spec, cfg, np.random.default_rng(0)).xy
    assert np.array_equal(picks[0], again)  # seeded
    assert len({p.tobytes() for p in picks}) > 1  # and the seed matters
    # A bare room has one skeleton point; the rest are spread by farthest-point sampling.
    room = GridSpec.covering(4.0, 4.0, RES)
    bare = ~rasterize_aabb(room, 0.1, 0.1, 3.9, 3.9)
    topped = find_waypoints(bare, room, WaypointConfig(min_count=3), np.random.default_rng(0))
    assert len(topped) == 3 and topped.kind.count("random") == 2
    assert np.min(np.hypot(*(topped.xy[1:] - topped.xy[0]).T)) > 2.0


def test_waypoints_reject_a_grid_without_room() -> None:
    spec = GridSpec.covering(1.0, 1.0, RES)
    static = ~rasterize_aabb(spec, 0.3, 0.3, 0.7, 0.7)
    with pytest.raises(SceneError):
        find_waypoints(static, spec, WaypointConfig(), np.random.default_rng(0))


# ---------------------------------------------------------------------- crowd


def _two_room_crowd(seed: int, count: int = 6) -> tuple[Crowd, GridSpec, np.ndarray]:
    spec, static = _two_rooms()
    wp = find_waypoints(static, spec, WaypointConfig(), np.random.default_rng(0))
    crowd = Crowd.spawn(static, spec, wp.xy, CrowdConfig(count=count), np.random.default_rng(seed))
    return crowd, spec, static


def test_crowd_is_deterministic_for_a_seed() -> None:
    runs = []
    for seed in (3, 3, 4):
        crowd, _, _ = _two_room_crowd(seed)
        for _ in range(50):
            crowd.step(0.1)
        runs.append((crowd.positions, crowd.goals, crowd.delay_s))
    assert all(np.array_equal(x, y) for x, y in zip(runs[0], runs[1], strict=True))
    assert not np.array_equal(runs[0][0], runs[2][0])


def test_people_stay_out_of_walls_and_reach_waypoints() -> None:
    crowd, spec, static = _two_room_crowd(5)
    r = crowd.config.radius_m
    worst = np.inf
    for _ in range(400):  # 40 s
        crowd.step(0.1)
        worst = min(worst, float(_exact_clearance(static, spec, crowd.positions).min()))
    assert worst >= r - RES  # the disc never covers a wall cell's centre (raster tolerance)
    arrived = {trip.person for trip in crowd.trips if trip.arrived}
    assert arrived == set(range(crowd.count))
    speeds = np.hypot(*crowd.velocities.T)
    assert np.all(speeds <= crowd.config.max_speed_factor * crowd.desired_speeds + 1e-9)


def test_a_queue_pressing_on_a_blocked_corridor_enters_no_wall_disc_or_person() -> None:
    # Single file (0.9 m) blocked by a disc: the people behind push the front ones, which
    # the soft forces alone would squeeze into the walls.
    spec, static = _corridor(0.9)
    wp = np.array([[0.6, 0.55], [9.4, 0.55]])
    crowd = Crowd.spawn(
        static,
        spec,
        wp,
        CrowdConfig(count=5, give_up_after_s=60.0),
        np.random.default_rng(0),
        starts=np.array([[0.6 + 0.6 * i, 0.55] for i in range(5)]),
        first_goals=np.ones(5, dtype=int),
    )
    disc = np.array([[6.0, 0.55, 0.25]])
    worst_wall = worst_disc = worst_pair = np.inf
    for _ in range(150):
        crowd.step(0.1, extra_discs=disc)
        p = crowd.positions
        worst_wall = min(worst_wall, float(_exact_clearance(static, spec, p).min()))
        worst_disc = min(worst_disc, float(surface_gaps(p, crowd.radii, disc).min()))
        pairs = surface_gaps(p, crowd.radii, np.hstack([p, crowd.radii[:, None]]))
        worst_pair = min(worst_pair, float(pairs[~np.eye(5, dtype=bool)].min()))
    assert worst_wall >= crowd.config.radius_m - RES
    assert worst_disc >= 0.0
    assert worst_pair >= 0.0
    assert crowd.clamped_moves.sum() > 0  # the constraint, not luck, kept them apart


def test_people_walk_round_a_standing_robot_never_into_it() -> None:
    spec, static = _corridor(2.0)
    wp = np.array([[0.6, 1.1], [9.4, 1.1]])
    crowd = Crowd.spawn(static, spec, wp, CrowdConfig(count=3), np.random.default_rng(0))
    robot = np.array([[5.0, 1.1, 0.25]])
    worst = np.inf
    for _ in range(300):  # 30 s
        crowd.step(0.1, extra_discs=robot)
        worst = min(worst, float(surface_gaps(crowd.positions, crowd.radii, robot).min()))
    assert worst >= 0.0
    assert sum(trip.arrived for trip in crowd.trips) >= 3


def test_free_walking_has_small_delay_and_progress_equals_route() -> None:
    spec, static = _corridor(1.6)
    wp = np.array([[0.6, 0.9], [9.4, 0.9]])
    crowd = Crowd.spawn(
        static,
        spec,
        wp,
        CrowdConfig(count=1),
        np.random.default_rng(0),
        starts=np.array([[0.6, 0.9]]),
        first_goals=np.array([1]),
    )
    for _ in range(120):
        crowd.step(0.1)
    first = crowd.trips[0]
    assert first.arrived and first.to_waypoint == 1
    assert first.route_length_m == pytest.approx(8.8, abs=0.05)
    assert first.progress_m == pytest.approx(first.route_length_m, abs=1e-6)
    assert 0.0 < first.delay_s < 1.0  # starting from rest costs about tau
    walked_free = first.route_length_m / first.desired_speed_mps
    assert first.end_s - first.start_s == pytest.approx(walked_free + first.delay_s)


def test_delay_counts_the_time_spent_blocked() -> None:
    spec, static = _corridor(0.9)  # single file: a disc in it blocks the way
    wp = np.array([[0.6, 0.55], [9.4, 0.55]])
    delays = []
    for blocked_s in (0.0, 6.0):
        crowd = Crowd.spawn(
            static,
            spec,
            wp,
            CrowdConfig(count=1),
            np.random.default_rng(0),
            starts=np.array([[0.6, 0.55]]),
            first_goals=np.array([1]),
        )
        t = 0.0
        while not crowd.trips:
            discs = np.array([[5.0, 0.55, 0.25]]) if t < blocked_s else None
            crowd.step(0.1, extra_discs=discs)
            t += 0.1
        delays.append(crowd.trips[0].delay_s)
    # Arriving at the disc takes ~3.5 s, so about 2.5 s of the 6 s are spent waiting.
    assert delays[1] - delays[0] > 2.0


def test_a_person_gives_up_a_trip_blocked_for_good() -> None:
    spec, static = _corridor(0.9)
    wp = np.array([[0.6, 0.55], [9.4, 0.55]])
    crowd = Crowd.spawn(
        static,
        spec,
        wp,
        CrowdConfig(count=1, give_up_after_s=5.0),
        np.random.default_rng(0),
        starts=np.array([[0.6, 0.55]]),
        first_goals=np.array([1]),
    )
    wall = np.array([[5.0, 0.55, 0.25]])
    for _ in range(150):
        crowd.step(0.1, extra_discs=wall)
    assert crowd.trips and not crowd.trips[0].arrived
    assert crowd.trips[0].to_waypoint == 1
    assert crowd.positions[0, 0] < 4.5


def test_same_seed_gives_the_same_people_on_a_locally_changed_grid() -> None:
    spec, static = _two_rooms()
    wp = find_waypoints(static, spec, WaypointConfig(), np.random.default_rng(0)).xy
    changed = static | rasterize_aabb(spec, 6.8, 3.2, 7.2, 3.6)  # a box in a far corner
    a = Crowd.spawn(static, spec, wp, CrowdConfig(count=5), np.random.default_rng(9))
    b = Crowd.spawn(changed, spec, wp, CrowdConfig(count=5), np.random.default_rng(9))
    assert np.array_equal(a.desired_speeds, b.desired_speeds)
    assert np.array_equal(a.goals, b.goals)


def test_box_discs_cover_the_box() -> None:
    discs = box_discs((1.0, 2.0), (0.9, 0.3), yaw_rad=0.7)
    assert len(discs) == 3
    u = np.linspace(-0.45, 0.45, 19)
    w = np.linspace(-0.15, 0.15, 7)
    gu, gw = np.meshgrid(u, w)
    c, s = np.cos(0.7), np.sin(0.7)
    pts = np.stack([1.0 + c * gu - s * gw, 2.0 + s * gu + c * gw], axis=-1).reshape(-1, 2)
    assert np.all(surface_gaps(pts, np.zeros(len(pts)), discs).min(axis=1) <= 1e-9)


def test_empty_crowd_and_bad_config() -> None:
    spec, static = _two_rooms()
    wp = find_waypoints(static, spec, WaypointConfig(), np.random.default_rng(0)).xy
    crowd = Crowd.spawn(static, spec, wp, CrowdConfig(count=0), np.random.default_rng(0))
    crowd.step(1.0)
    assert crowd.positions.shape == (0, 2) and crowd.time_s == pytest.approx(1.0)
    with pytest.raises(ParamsError):
        CrowdConfig(speed_min_mps=1.5, speed_max_mps=1.0)
    with pytest.raises(SceneError):
        Crowd.spawn(static, spec, wp[:1], CrowdConfig(count=1), np.random.default_rng(0))
