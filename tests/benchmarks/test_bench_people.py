"""Speed of the pedestrian pieces: one simulated minute, 20 people, one robot.

Run with ``pytest tests/benchmarks/test_bench_people.py --benchmark-enable``; the real-time
factor (simulated seconds per wall-clock second) is in the benchmark's ``extra_info`` and
printed. Target (issue 15): >= 20x on one core. In normal runs pyproject's
``--benchmark-disable`` makes it a single call, a smoke test of the full-size map. The
numba kernels are compiled (or loaded from the on-disk cache) before timing.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from namo_cli.geometry.astar import shortest_path
from namo_cli.geometry.grid import GridSpec, rasterize_aabb
from namo_cli.geometry.inflate import inflate
from namo_cli.people.crowd import Crowd, CrowdConfig
from namo_cli.people.local_planner import LocalPlannerConfig, local_velocity, static_clearance
from namo_cli.people.waypoints import WaypointConfig, find_waypoints

pytestmark = pytest.mark.benchmark(group="people")

RES = 0.025
SIDE_M = 20.0
SIM_S = 60.0


def _floor() -> tuple[GridSpec, np.ndarray]:
    """20 x 20 m: a 1.6 m east-west corridor, four rooms each side with 1 m doors."""
    spec = GridSpec.covering(SIDE_M, SIDE_M, RES)
    static = ~rasterize_aabb(spec, 0.1, 0.1, SIDE_M - 0.1, SIDE_M - 0.1)
    y_lo, y_hi = 9.2, 10.8
    for x0 in (0.0, 5.0, 10.0, 15.0):
        for y, door in ((y_lo, (x0 + 2.0, x0 + 3.0)), (y_hi, (x0 + 2.0, x0 + 3.0))):
            static |= rasterize_aabb(spec, x0, y - 0.1, door[0], y)
            static |= rasterize_aabb(spec, door[1], y - 0.1, x0 + 5.0, y)
        static |= rasterize_aabb(spec, x0 + 4.95, 0.0, x0 + 5.05, y_lo)
        static |= rasterize_aabb(spec, x0 + 4.95, y_hi, x0 + 5.05, SIDE_M)
        static |= rasterize_aabb(spec, x0 + 1.0, 3.0, x0 + 3.0, 4.0)  # a table per room
        static |= rasterize_aabb(spec, x0 + 1.0, 16.0, x0 + 3.0, 17.0)
    return spec, static


def _setup() -> dict:
    spec, static = _floor()
    waypoints = find_waypoints(static, spec, WaypointConfig(), np.random.default_rng(0))
    start, goal = (1.0, 10.0), (19.0, 10.0)
    free = ~inflate(static, 0.25, RES)
    path = shortest_path(free, spec.world_to_cell(*start), spec.world_to_cell(*goal), RES)
    assert path is not None
    crowd = Crowd.spawn(
        static,
        spec,
        waypoints.xy,
        CrowdConfig(count=20),
        np.random.default_rng(1),
        avoid_discs=np.array([[*start, 0.5]]),
    )
    return {
        "spec": spec,
        "free": free,
        "clear": static_clearance(static, spec),
        "path": spec.cells_to_world(path.cells),
        "crowd": crowd,
    }


def _simulate(state: dict, duration_s: float) -> dict:
    """The robot drives the corridor back and forth among the people."""
    cfg = LocalPlannerConfig()
    crowd, spec, clear = state["crowd"], state["spec"], state["clear"]
    path = state["path"]
    p, v, index = path[0].copy(), np.zeros(2), 0
    contacts, reached, replans = 0, 0, 0
    for _ in range(round(duration_s / cfg.control_period_s)):
        cmd = local_velocity(
            p, v, path, clear, spec, crowd.positions, crowd.velocities, crowd.radii, cfg, index
        )
        index = cmd.path_index
        if cmd.reached:
            path, index, reached = path[::-1].copy(), 0, reached + 1
        elif not cmd.path_visible:  # stepped aside out of sight of the path: re-plan
            cells = shortest_path(
                state["free"], spec.world_to_cell(*p), spec.world_to_cell(*path[-1]), RES
            )
            if cells is not None:
                path, index, replans = spec.cells_to_world(cells.cells), 0, replans + 1
        v = cmd.velocity_mps
        p = p + v * cfg.control_period_s
        crowd.step(
            cfg.control_period_s,
            extra_discs=np.array([[*p, cfg.radius_m]]),
            extra_velocities=v[None],
        )
        gaps = np.hypot(*(crowd.positions - p).T) - cfg.radius_m - crowd.radii
        contacts += int((gaps < 0).sum())
    return {
        "contacts": contacts,
        "reached": reached,
        "replans": replans,
        "trips": len(crowd.trips),
    }


def test_one_minute_20_people_with_robot(benchmark) -> None:
    _simulate(_setup(), 1.0)  # compile / load the numba caches
    walls: list[float] = []

    def run(state: dict) -> dict:
        t0 = time.perf_counter()
        out = _simulate(state, SIM_S)
        walls.append(time.perf_counter() - t0)
        return out

    out = benchmark.pedantic(run, setup=lambda: ((_setup(),), {}), rounds=3, iterations=1)
    factor = SIM_S / min(walls)
    benchmark.extra_info["real_time_factor"] = round(factor, 1)
    print(f"\npeople: {SIM_S:.0f} s simulated in {min(walls):.2f} s: {factor:.1f}x real time")
    assert out["contacts"] == 0
    assert out["trips"] > 0


def test_crowd_alone_one_minute_20_people(benchmark) -> None:
    """The crowd without the robot, to split the cost between crowd and planner."""
    walls: list[float] = []

    def run(state: dict) -> int:
        t0 = time.perf_counter()
        for _ in range(round(SIM_S / 0.1)):
            state["crowd"].step(0.1)
        walls.append(time.perf_counter() - t0)
        return len(state["crowd"].trips)

    trips = benchmark.pedantic(run, setup=lambda: ((_setup(),), {}), rounds=3, iterations=1)
    factor = SIM_S / min(walls)
    benchmark.extra_info["real_time_factor"] = round(factor, 1)
    print(f"\ncrowd alone: {SIM_S:.0f} s simulated in {min(walls):.2f} s: {factor:.1f}x real time")
    assert trips > 0


def test_one_minute_20_people_in_the_pybullet_world(benchmark) -> None:
    """The same floor as a scene in the pybullet world: the crowd advanced every physics
    step (1/60 s) as the world's companion, the motion guard on, the robot following the
    corridor with the dynamic-window follower (what an episode with people runs)."""
    from namo_cli.params import load_params
    from namo_cli.people.dwa_follow import follow_path_among_people
    from namo_cli.people.pedestrians import Pedestrians
    from namo_cli.scenes.raster import rasterize_scene
    from namo_cli.scenes.scene import Rect, Scene
    from namo_cli.sim.world import World

    params = load_params(None)
    rects = []
    for x0 in (0.0, 5.0, 10.0, 15.0):
        for y in (9.2, 10.8):
            rects += [Rect(x0, y - 0.1, x0 + 2.0, y), Rect(x0 + 3.0, y - 0.1, x0 + 5.0, y)]
        rects += [Rect(x0 + 4.95, 0.0, x0 + 5.05, 9.2), Rect(x0 + 4.95, 10.8, x0 + 5.05, SIDE_M)]
    scene = Scene(
        name="floor", kind="test", width_m=SIDE_M, height_m=SIDE_M,
        start_region=Rect(0.5, 9.5, 1.5, 10.5), goal_region=Rect(18.5, 9.5, 19.5, 10.5),
        static=tuple(rects),
    )  # fmt: skip
    grid = rasterize_scene(scene, params.grid.resolution_m)
    waypoints = find_waypoints(grid.static, grid.spec, WaypointConfig(), np.random.default_rng(0))
    cpu: list[float] = []
    out: dict = {}

    def run() -> None:
        crowd = Crowd.spawn(
            grid.static, grid.spec, waypoints.xy, CrowdConfig(count=20),
            np.random.default_rng(1), avoid_discs=np.array([[1.0, 10.0, 1.0]]),
        )  # fmt: skip
        with World.from_scene(scene, params.robot, params.sim, start_pose=(1.0, 10.0, 0.0)) as w:
            people = Pedestrians(
                crowd, params.people, params.robot.radius_m, params.robot.accel_mps2, {},
                grid.static,
            ).install(w)  # fmt: skip
            assert w.robot is not None
            path = np.array([[1.0, 10.0], [19.0, 10.0]])
            t0 = time.process_time()
            while w.time_s < SIM_S:
                follow_path_among_people(
                    w, w.robot, path, params.robot, params.sim, people,
                    static=grid.static, spec=grid.spec, budget_s=SIM_S - w.time_s,
                )  # fmt: skip
                path = path[::-1].copy()
            cpu.append(time.process_time() - t0)
            out.update(people.metrics(), simulated_s=w.time_s)

    benchmark.pedantic(run, rounds=2, iterations=1)
    factor = out["simulated_s"] / min(cpu)
    benchmark.extra_info["real_time_factor"] = round(factor, 1)
    print(f"\nin-world people: {out['simulated_s']:.0f} s in {min(cpu):.2f} s CPU: {factor:.1f}x")
    assert out["people_contacts"] == 0
    assert out["people_trips"] > 0
