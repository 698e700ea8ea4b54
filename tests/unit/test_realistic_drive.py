"""The differential-drive base, its followers, the non-holonomic pull planner, contacts."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from namo_cli.geometry.grid import GridSpec, rasterize_aabb
from namo_cli.params import Params, RealisticParams
from namo_cli.planning.motion import MOVE_ANGLES_RAD, grasp_pose, plan_pull, translation_mask
from namo_cli.platforms.tiers import realistic_params
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.sim.diffdrive import RealisticWorld
from namo_cli.sim.drive import drive_path, follow_pull, pull_primitives, turn_to
from namo_cli.sim.noise import Perception, noise_generators, silenced

QUIET = silenced(RealisticParams())


def setup(
    noise: RealisticParams = QUIET,
    pose: tuple[float, float, float] = (0.8, 0.8, 0.0),
    boxes: tuple[MovableBox, ...] = (),
    static: tuple[Rect, ...] = (),
    seed: int = 0,
) -> tuple[RealisticWorld, Perception, Params]:
    params = realistic_params(dataclasses.replace(Params(), realistic=noise))
    scene = Scene(
        name="drive",
        kind="custom",
        width_m=6.0,
        height_m=3.0,
        start_region=Rect(0.3, 0.3, 1.0, 1.0),
        goal_region=Rect(5.0, 2.0, 5.7, 2.7),
        boxes=boxes,
        static=static,
    )
    gens = noise_generators(0, "drive", seed)
    world = RealisticWorld.build(scene, params, pose, gens["command"])
    return world, Perception(noise, gens), params


def test_moves_only_along_its_heading_and_turns_at_its_efficiency() -> None:
    world, _, params = setup(pose=(1.0, 1.5, 0.5))
    with world:
        base = world.base
        for _ in range(60):
            base.drive(0.4, 0.0)
            world.step()
        vx, vy, _ = base.velocity()
        yaw = base.pose()[2]
        # No sideways velocity: the unicycle constraint.
        assert abs(-math.sin(yaw) * vx + math.cos(yaw) * vy) < 1e-3
        assert math.hypot(vx, vy) == pytest.approx(0.4, abs=0.02)
        base.stop()
        world.step(30)
        x0, y0, yaw0 = base.pose()
        for _ in range(120):
            base.drive(0.0, 1.0)
            world.step()
        turned = base.pose()[2] - yaw0
        eff = params.realistic.turn_efficiency
        # 2 s at 1 rad/s commanded, minus the yaw-acceleration ramp (1/3 s at 3 rad/s^2).
        assert turned == pytest.approx(eff * (2.0 - 1.0 / 6.0), rel=0.08)
        assert base.pose()[:2] == pytest.approx((x0, y0), abs=2e-3)  # in place


def test_follows_an_l_path_and_turns_to_a_heading() -> None:
    world, per, params = setup()
    with world:
        path = np.array([[0.8, 0.8], [2.3, 0.8], [2.3, 1.8]])
        res = drive_path(world, world.base, per, path, params.realistic, params.sim, budget_s=30)
        assert res.reached
        assert math.dist(world.robot.pose()[:2], (2.3, 1.8)) <= params.sim.goal_tolerance_m
        assert 5.0 < res.time_s < 12.0
        res = turn_to(world, world.base, per, -math.pi / 2, budget_s=20)
        assert res.reached and world.robot.pose()[2] == pytest.approx(-math.pi / 2, abs=0.05)
        # Reverse straight, holding the line, within 1 cm along the track.
        start = np.array(world.robot.pose()[:2])
        res = drive_path(
            world,
            world.base,
            per,
            np.array([start, start + np.array([0.0, 0.8])]),
            params.realistic,
            params.sim,
            budget_s=20,
            tolerance_m=0.01,
            reverse=True,
            along_track=True,
        )
        assert res.reached
        assert world.robot.pose()[1] == pytest.approx(start[1] + 0.8, abs=0.02)
        assert world.robot.pose()[2] == pytest.approx(-math.pi / 2, abs=0.15)  # still facing -y


def _trajectory(noise: RealisticParams, seed: int = 0) -> np.ndarray:
    world, per, params = setup(noise, seed=seed)
    out = []
    with world:
        drive_path(
            world,
            world.base,
            per,
            np.array([[0.8, 0.8], [3.5, 0.8], [3.5, 2.2]]),
            params.realistic,
            params.sim,
            budget_s=30,
            on_step=lambda w: out.append(w.robot.pose()),
        )
    return np.asarray(out)


def test_command_noise_alone_changes_the_trajectory_reproducibly() -> None:
    quiet = _trajectory(QUIET)
    assert np.array_equal(quiet, _trajectory(QUIET))
    noisy_params = dataclasses.replace(QUIET, command_noise=0.2)
    noisy = _trajectory(noisy_params)
    assert np.array_equal(noisy, _trajectory(noisy_params))  # same seed, same run
    n = min(len(quiet), len(noisy))
    assert np.abs(noisy[:n, :2] - quiet[:n, :2]).max() > 0.005
    assert not np.array_equal(noisy, _trajectory(noisy_params, seed=1))


def test_translation_mask_allows_only_moves_along_the_heading() -> None:
    assert translation_mask(16, 0.3, nonholonomic=False).all()
    mask = translation_mask(16, 0.0, nonholonomic=True)
    for k in range(16):
        yaw = 2 * math.pi * k / 16
        for m in np.flatnonzero(mask[k]):
            off = abs(math.remainder(MOVE_ANGLES_RAD[m] - yaw, math.pi))
            assert off < 1e-9  # exactly forward or backward
        assert mask[k].sum() == (2 if k % 2 == 0 else 0)


def test_nonholonomic_pull_into_the_alcove_drives_along_its_heading() -> None:
    res = 0.025
    spec = GridSpec.covering(6.0, 3.0, res)
    occ = rasterize_aabb(spec, 0, 0, 6, 0.9)
    occ |= rasterize_aabb(spec, 0, 2.1, 3.0, 3)
    occ |= rasterize_aabb(spec, 4.0, 2.1, 6, 3)
    box, size = (3.5, 1.5, 0.0), (0.4, 0.4)
    g = grasp_pose(box, size, (1.0, 1.5), 0.25, 0.05)
    plan = plan_pull(occ, spec, g[:2], g[2], box, size, (3.5, 2.55), 0.25, nonholonomic=True)
    assert plan is not None
    assert np.allclose(plan.box_poses[-1, :2], (3.5, 2.55))
    poses = plan.robot_poses
    # Between the exact first and last points, every translation is along the heading.
    for a, b in itertools.pairwise(poses[1:-1]):
        d = b[:2] - a[:2]
        if np.hypot(*d) > 1e-9:
            assert abs(b[2] - a[2]) < 1e-9
            assert abs(math.remainder(math.atan2(d[1], d[0]) - a[2], math.pi)) < 1e-6
    kinds = [k for k, _ in pull_primitives(poses)]
    assert "turn" in kinds and "drive" in kinds


@pytest.mark.parametrize("stop_after_m", [None, 0.3])
def test_follow_pull_drags_the_box_to_the_stock_pose_or_stops_at_a_slip(
    stop_after_m: float | None,
) -> None:
    box = MovableBox("box1", 2.5, 1.5, 0.4, 0.4)
    world, per, params = setup(pose=(2.0, 1.5, 0.0), boxes=(box,))
    with world:
        spec = GridSpec.covering(6.0, 3.0, 0.025)
        occ = np.zeros(spec.shape, dtype=bool)
        plan = plan_pull(
            occ,
            spec,
            (2.0, 1.5),
            0.0,
            (2.5, 1.5, 0.0),
            (0.4, 0.4),
            (1.6, 2.2),
            0.25,
            nonholonomic=True,
        )
        assert plan is not None
        world.base.attach(world.box_ids["box1"])
        res = follow_pull(
            world,
            world.base,
            per,
            plan.robot_poses,
            params.realistic,
            params.sim,
            budget_s=60,
            lever_m=0.5,
            stop_after_m=stop_after_m,
        )
        bx, by, _ = world.box_pose("box1")
        if stop_after_m is None:
            assert res.reached
            assert math.hypot(bx - 1.6, by - 2.2) < 0.06
        else:
            # The drawn slip stops the pull part-way (the caller lets the box go).
            assert res.reason == "slip"
            moved = math.hypot(bx - 2.5, by - 1.5)
            assert 0.1 < moved < 0.5 and math.hypot(bx - 1.6, by - 2.2) > 0.3


def test_contact_with_a_wall_is_logged() -> None:
    wall = (Rect(2.0, 0.0, 2.2, 3.0),)
    world, per, params = setup(static=wall, pose=(1.0, 1.5, 0.0))
    with world:
        res = drive_path(
            world,
            world.base,
            per,
            np.array([[1.0, 1.5], [3.0, 1.5]]),
            params.realistic,
            params.sim,
            budget_s=15,
            stuck_s=2.0,
        )
        assert not res.reached and res.reason == "stuck"
        log = world.contacts.summary()
        assert log["n_collisions"] >= 1
        assert log["collisions"][0]["kind"] == "robot-static"
        assert log["contact_s"] > 0.5


def test_save_and_restore_reruns_identically_with_command_noise() -> None:
    world, _, _ = setup(dataclasses.replace(QUIET, command_noise=0.2))
    with world:
        state = world.save_state()

        def run() -> tuple[float, float, float]:
            for _ in range(90):
                world.base.drive(0.3, 0.5)
                world.step()
            return world.robot.pose()

        first = run()
        world.restore_state(state)
        assert run() == pytest.approx(first, abs=1e-9)
