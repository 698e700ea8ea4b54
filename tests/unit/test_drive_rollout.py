"""The realistic tier's traverse time is the drive's own law rolled out without noise.

The rollout must give the time ``drive_path`` takes in pybullet with the noise off, to
the physics step, on paths with the turns an A* path has; and with the noise on it must
be the better estimate than length / speed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from namo_cli.params import Params, RealisticParams
from namo_cli.platforms.realistic import traverse_time_s
from namo_cli.platforms.tiers import realistic_params
from namo_cli.sim.carrot import rollout_time_s
from namo_cli.sim.drive import drive_path
from namo_cli.sim.noise import silenced
from tests.unit.test_realistic_drive import setup

PATHS = {
    "straight": [[0.8, 0.8], [4.8, 0.8]],
    "l_corner": [[0.8, 0.8], [3.3, 0.8], [3.3, 2.4]],
    "staircase": [[0.8, 0.8], [1.6, 0.8], [2.2, 1.4], [3.6, 1.4], [4.0, 1.8], [5.2, 1.8]],
    "hairpin": [[0.8, 0.8], [4.0, 0.8], [4.0, 2.2], [1.2, 2.2]],
}


def drive(noise: RealisticParams, path: np.ndarray, yaw: float, seed: int = 0) -> float:
    world, perception, params = setup(noise, pose=(*path[0], yaw), seed=seed)
    with world:
        res = drive_path(world, world.base, perception, path, noise, params.sim, budget_s=120)
    assert res.reached
    return res.time_s


@pytest.mark.parametrize("name", sorted(PATHS))
@pytest.mark.parametrize("yaw", [0.0, 2.5])
def test_the_rollout_is_the_noise_free_drive_to_the_step(name: str, yaw: float) -> None:
    params = realistic_params(Params())
    quiet = silenced(params.realistic)
    path = np.array(PATHS[name])
    predicted = rollout_time_s(path, yaw, quiet, params.sim)
    assert predicted == pytest.approx(drive(quiet, path, yaw), abs=1.5 * params.sim.time_step_s)


def test_the_rollout_pays_for_turns_starts_and_stops() -> None:
    params = realistic_params(Params())
    r = params.realistic
    straight = np.array(PATHS["straight"])
    facing = traverse_time_s(4.0, straight, 0.0, params)
    # Accelerating from and braking to standstill cost time over length / speed.
    assert facing > 4.0 / r.speed_mps + 0.3
    # Facing away: a half turn first, at the achieved yaw rate at best.
    away = traverse_time_s(4.0, straight, math.pi, params)
    assert away - facing > 0.8 * math.pi / (r.yaw_rate_radps * r.turn_efficiency)
    hairpin = np.array(PATHS["hairpin"])
    length = float(np.hypot(*np.diff(hairpin, axis=0).T).sum())
    assert traverse_time_s(length, hairpin, 0.0, params) > length / r.speed_mps + 2.0


def test_a_path_of_one_point_takes_no_time() -> None:
    params = realistic_params(Params())
    assert traverse_time_s(0.0, np.array([[1.0, 1.0]]), 0.0, params) == 0.0


def test_the_rollout_always_ends() -> None:
    """Random grid-like paths (8-connected runs, no turn sharper than 90 degrees, as on
    an A* path): the rollout arrives within its budget and never beats the straight line
    to the end."""
    params = realistic_params(Params())
    rng = np.random.default_rng(3)
    moves = np.array([[1, 0], [0, 1], [-1, 0], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]])
    for _ in range(40):
        steps = [moves[rng.integers(0, 8)]]
        while len(steps) < int(rng.integers(2, 12)):
            step = moves[rng.integers(0, 8)]
            if step @ steps[-1] >= 0:  # turns of at most 90 degrees, as on an A* path
                steps.append(step)
        steps = np.array(steps)
        runs = steps * rng.uniform(0.1, 1.5, size=(len(steps), 1))
        path = np.vstack([[0.0, 0.0], np.cumsum(runs, axis=0)])
        length = float(np.hypot(*np.diff(path, axis=0).T).sum())
        budget = 4.0 * length / params.realistic.speed_mps + 60.0
        t = rollout_time_s(
            path, float(rng.uniform(-math.pi, math.pi)), params.realistic, params.sim
        )
        tol = params.sim.goal_tolerance_m / params.realistic.speed_mps
        line = float(np.hypot(*(path[-1] - path[0])))
        assert line / params.realistic.speed_mps - tol <= t < budget


def test_with_noise_the_rollout_is_nearer_than_length_over_speed() -> None:
    params = realistic_params(Params())
    path = np.array(PATHS["staircase"])
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    realised = np.mean([drive(params.realistic, path, 0.0, seed) for seed in range(3)])
    rollout = rollout_time_s(path, 0.0, params.realistic, params.sim)
    assert abs(rollout - realised) < abs(length / params.realistic.speed_mps - realised)
