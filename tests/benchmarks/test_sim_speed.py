"""Speed of the pybullet layer: real-time factor of path following, and one lidar scan.

Run with ``pytest tests/benchmarks --benchmark-enable -s`` to see the numbers (aims:
real-time factor 50x with a 10 Hz lidar, a 360-ray scan in 2 ms). They are recorded in
``extra_info``, never asserted: a shared machine would make a timed test fail for
nothing. With pyproject's ``--benchmark-disable`` each runs once, checking behaviour.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from namo_cli.params import RobotParams, SensingParams, SimParams
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.sim.follower import follow_path
from namo_cli.sim.lidar import detect_boxes, scan
from namo_cli.sim.world import World

pytestmark = pytest.mark.benchmark(group="sim")

ROBOT = RobotParams()
SIM = SimParams()
SENSING = SensingParams()
# a corridor with an alcove and clutter, as in ../shared/notes/pybullet.md
SCENE = Scene(
    name="bench",
    kind="custom",
    width_m=7.0,
    height_m=3.0,
    start_region=Rect(0.3, 0.3, 0.9, 0.9),
    goal_region=Rect(4.3, 1.3, 4.9, 1.9),
    static=(
        Rect(0.0, 1.2, 3.8, 1.4),
        Rect(5.4, 1.2, 7.0, 1.4),
        Rect(2.0, 2.4, 2.6, 3.0),
        Rect(6.2, 0.0, 7.0, 0.5),
    ),
    boxes=(
        MovableBox("b1", 3.0, 2.0, 0.4, 0.4, 0.0, 5.0),
        MovableBox("b2", 6.0, 2.4, 0.4, 0.3, 0.5, 5.0),
    ),
)
PATH = np.array([[0.6, 0.6], [4.6, 0.6], [4.6, 1.6]])  # 5 m


def _follow_with_lidar() -> tuple[float, float, int]:
    """Follow the 5 m path scanning at 10 Hz; returns (simulated s, wall s, scans)."""
    with World.from_scene(SCENE, ROBOT, SIM, start_pose=(0.6, 0.6, 0.0)) as world:
        robot = world.robot
        assert robot is not None
        seen: set[str] = set()
        scans = [0]

        def monitor(w: World) -> bool:
            scans[0] += 1
            seen.update(detect_boxes(scan(w, robot.pose(), SENSING), w, SENSING))
            return False

        t0 = time.perf_counter()
        res = follow_path(world, robot, PATH, ROBOT, SIM, monitor=monitor, monitor_period_s=0.1)
        wall = time.perf_counter() - t0
        assert res.reached
        assert "b1" in seen  # the box beside the path entered the detection range
        return res.time_s, wall, scans[0]


def test_follow_path_real_time_factor(benchmark) -> None:
    sim_s, wall_s, scans = benchmark.pedantic(_follow_with_lidar, rounds=3, iterations=1)
    rtf = sim_s / wall_s
    benchmark.extra_info.update(sim_s=sim_s, wall_s=wall_s, rtf=rtf, scans=scans)
    print(f"\nfollow 5 m + lidar 10 Hz: {sim_s:.2f} s simulated in {wall_s:.3f} s -> {rtf:.0f}x")
    assert 10.0 < sim_s < 12.5


def test_lidar_scan_time(benchmark) -> None:
    with World.from_scene(SCENE, ROBOT, SIM, start_pose=(2.0, 0.6, 0.0)) as world:
        pose = (2.0, 0.6, 0.0)
        scan(world, pose, SENSING)
        n = 200
        t0 = time.perf_counter()
        for _ in range(n):
            scan(world, pose, SENSING)
        per_scan_s = (time.perf_counter() - t0) / n
        lidar = benchmark(scan, world, pose, SENSING)
        benchmark.extra_info["per_scan_ms"] = per_scan_s * 1e3
        print(f"\none {SENSING.lidar_rays}-ray scan: {per_scan_s * 1e3:.2f} ms")
        assert lidar.hit.mean() > 0.8  # the corridor's far end lies beyond 5 m
