"""The realistic tier's noise sources, each switched on alone, and the estimated state."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from namo_cli.params import Params, RealisticParams
from namo_cli.planning.motion import grasp_candidates
from namo_cli.platforms.tiers import realistic_params
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.sim.diffdrive import RealisticWorld
from namo_cli.sim.noise import OUProcess, Perception, noise_generators, silenced

#: Every noise source off: the realistic tier's parameters with exact sensing and acting.
QUIET = silenced(RealisticParams())


def room() -> Scene:
    return Scene(
        name="room",
        kind="custom",
        width_m=4.0,
        height_m=3.0,
        start_region=Rect(0.3, 0.3, 1.0, 1.0),
        goal_region=Rect(3.0, 2.0, 3.7, 2.7),
        static=(Rect(2.0, 2.2, 2.4, 3.0),),
        boxes=(MovableBox("box1", 2.0, 1.2, 0.4, 0.4),),
    )


def perceive(noise: RealisticParams, seed: int = 0) -> tuple[RealisticWorld, Perception]:
    params = realistic_params(dataclasses.replace(Params(), realistic=noise))
    gens = noise_generators(params.seed, "room", seed)
    world = RealisticWorld.build(room(), params, (0.8, 1.2, 0.0), gens["command"])
    return world, Perception(noise, gens)


def test_every_source_off_is_exact() -> None:
    world, per = perceive(QUIET)
    with world:
        world.step(30)
        assert per.pose(world) == pytest.approx(world.robot.pose())
        assert per.box_estimate(world, "box1") == pytest.approx(world.box_pose("box1"))
        assert not per.load_fails() and per.slip_share() is None


def test_lidar_noise_alone_changes_the_ranges_by_about_its_std() -> None:
    world, exact = perceive(QUIET)
    with world:
        clean = exact.scan(world, Params().sensing)
        noisy_per = Perception(
            silenced(RealisticParams(), lidar_range_std_m=0.02), noise_generators(0, "room", 0)
        )
        noisy = noisy_per.scan(world, Params().sensing)
    diff = noisy.ranges_m - clean.ranges_m
    assert np.array_equal(noisy.hit_body, clean.hit_body)  # same rays, same bodies
    assert 0.01 < np.std(diff) < 0.03
    assert noisy.origin_xy == pytest.approx(clean.origin_xy)  # localisation untouched


def test_localisation_noise_alone_moves_the_estimate_not_the_robot() -> None:
    noise = silenced(RealisticParams(), localisation_drift_m=0.03, localisation_drift_rad=0.02)
    world, per = perceive(noise)
    with world:
        errors = []
        for _ in range(40):
            world.step(6)  # 0.1 s: one estimate update
            est, true = per.pose(world), world.robot.pose()
            errors.append(math.hypot(est[0] - true[0], est[1] - true[1]))
        assert world.robot.pose()[:2] == pytest.approx((0.8, 1.2), abs=1e-3)
        # A bounded random walk: off by about its std, not by metres, and it moves.
        assert 0.005 < np.mean(errors) < 0.1
        assert np.std(errors) > 0
        # The scan is read in the estimated frame, the box seen through it.
        sc = per.scan(world, Params().sensing)
        assert sc.origin_xy == pytest.approx(per.pose(world)[:2])
        bx, by, _ = per.box_estimate(world, "box1")
        assert math.hypot(bx - 2.0, by - 1.2) > 1e-4


def test_box_pose_noise_alone_moves_the_grasp() -> None:
    noise = silenced(RealisticParams(), box_pose_std_m=0.02, box_yaw_std_rad=0.03)
    world, per = perceive(noise)
    with world:
        true_box = world.box_pose("box1")
        est_box = per.box_estimate(world, "box1")
        assert per.pose(world) == pytest.approx(world.robot.pose())  # robot exact
    true_grasp = grasp_candidates(true_box, (0.4, 0.4), (0.8, 1.2), 0.25, 0.05)[0]
    est_grasp = grasp_candidates(est_box, (0.4, 0.4), (0.8, 1.2), 0.25, 0.05)[0]
    shift = math.hypot(est_grasp[0] - true_grasp[0], est_grasp[1] - true_grasp[1])
    assert 1e-4 < shift < 0.15


def test_load_failures_and_slips_forced_then_drawn() -> None:
    forced = dataclasses.replace(QUIET, forced_load_failures=1, forced_slips=1)
    per = Perception(forced, noise_generators(0, "room", 0))
    assert per.load_fails() and not per.load_fails()  # the first attempt only
    assert per.slip_share() == 0.5 and per.slip_share() is None
    always = dataclasses.replace(QUIET, load_failure_prob=1.0, slip_prob=1.0)
    per = Perception(always, noise_generators(0, "room", 0))
    assert all(per.load_fails() for _ in range(5))
    shares = [per.slip_share() for _ in range(5)]
    assert all(s is not None and 0.2 <= s <= 0.8 for s in shares)


def test_streams_are_reproducible_and_independent() -> None:
    a = noise_generators(0, "room", 3)
    b = noise_generators(0, "room", 3)
    c = noise_generators(0, "room", 4)
    assert a["lidar"].random() == b["lidar"].random()
    assert a["box"].random() != c["box"].random()
    # Drawing from one source leaves the others' streams where they were.
    a["lidar"].random(100)
    assert a["load"].random() == b["load"].random()


def test_ou_process_is_bounded_with_its_stationary_std() -> None:
    proc = OUProcess(np.array([0.05]), 1.0, np.random.default_rng(0))
    samples = [float(proc.advance(0.1)[0]) for _ in range(20000)]
    assert np.std(samples) == pytest.approx(0.05, rel=0.15)
    silent = OUProcess(np.array([0.0, 0.0]), 1.0, np.random.default_rng(0))
    assert np.all(silent.advance(1.0) == 0.0)


def test_silenced_switches_every_source_off_but_the_kept_one() -> None:
    quiet = silenced(RealisticParams(), command_noise=0.3)
    assert quiet.command_noise == 0.3 and quiet.lidar_range_std_m == 0.0
    assert quiet.slip_prob == 0.0 and quiet.turn_efficiency == RealisticParams().turn_efficiency
    with pytest.raises(ValueError, match="turn_efficiency"):
        silenced(RealisticParams(), turn_efficiency=1.0)
