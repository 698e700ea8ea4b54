"""One contract over every registered platform, the way Gymnasium checks every env.

Each tier of :data:`namo_cli.platforms.tiers.TIERS` must: implement the platform
protocol; play an episode to the goal through the one episode loop (a removal where no
detour exists); remove a box from scratch (a removal-time sample); restore a snapshot to
the same state, so that an oracle's branches are honest; and give the same episode for
the same seed. A new tier passes these or does not land.
"""

from __future__ import annotations

import dataclasses
import inspect
import math

import pytest

from namo_cli.belief import Belief, KnownBox
from namo_cli.episode import EpisodeRecord, EpisodeRunner, run_episode
from namo_cli.geometry.social import social_cost_map
from namo_cli.params import Params
from namo_cli.platforms.base import Platform
from namo_cli.platforms.tiers import TIERS, tier_spec
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.scenes.scene import MovableBox, Rect, Scene
from namo_cli.stock.proposers import SearchProposer
from namo_cli.strategies import RemovalStrategy
from namo_cli.timing import PlanningClock

PROPOSER = SearchProposer(120, 1.0)
TIER_NAMES = sorted(TIERS)


def corridor() -> Scene:
    """A 1.2 m corridor blocked by a box, an alcove above it: no detour, one stock place."""
    return Scene(
        name="corridor",
        kind="custom",
        width_m=6.0,
        height_m=3.2,
        static=(Rect(0, 0, 6, 0.9), Rect(0, 2.1, 2.9, 3.2), Rect(4.1, 2.1, 6.0, 3.2)),
        boxes=(MovableBox("box1", 3.5, 1.5, 0.4, 0.4),),
        start_region=Rect(0.4, 1.3, 0.9, 1.7),
        goal_region=Rect(5.1, 1.3, 5.6, 1.7),
    )


def episode(tier: str, seed: int = 1) -> EpisodeRecord:
    return run_episode(corridor(), RemovalStrategy(), seed, Params(), PROPOSER, tier=tier)


@pytest.mark.parametrize("tier", TIER_NAMES)
def test_the_platform_implements_the_protocol(tier: str) -> None:
    spec = tier_spec(tier)
    cls = spec.load_platform().PLATFORM
    for name, member in inspect.getmembers(Platform, inspect.isfunction):
        if not name.startswith("_"):
            assert callable(getattr(cls, name, None)), f"{cls.__name__} lacks {name}"
            wanted = list(inspect.signature(member).parameters)
            got = list(inspect.signature(getattr(cls, name)).parameters)
            assert got == wanted, f"{cls.__name__}.{name}{got} != protocol {wanted}"
    assert spec.stage_id("benchmark").startswith("benchmark")
    assert spec.table_file.endswith(".md")


@pytest.mark.parametrize("tier", TIER_NAMES)
def test_an_episode_removes_the_box_and_reaches_the_goal(tier: str) -> None:
    rec = episode(tier)
    assert rec.success, rec.failure_reason
    assert rec.tier == tier
    assert [d["action"] for d in rec.decisions][:1] == ["remove"]
    assert any(r["success"] for r in rec.removals)
    goal = rec.goal_xy_m
    assert math.dist(rec.trajectory_xy_m[-1], goal) < 0.2
    assert rec.total_s == pytest.approx(rec.execution_s + rec.planning_s)
    assert rec.extra["goal_error_m"] < 0.2 and rec.extra["n_replans"] >= 0


@pytest.mark.parametrize("tier", TIER_NAMES)
def test_same_seed_same_episode(tier: str) -> None:
    a, b = episode(tier), episode(tier)
    assert a.trajectory_xy_m == b.trajectory_xy_m
    assert a.execution_s == b.execution_s and a.boxes_final == b.boxes_final


@pytest.mark.parametrize("tier", TIER_NAMES)
def test_a_removal_from_scratch(tier: str) -> None:
    spec = tier_spec(tier)
    params = spec.effective_params(Params())
    scene = corridor()
    grid = rasterize_scene(scene, params.grid.resolution_m)
    belief = Belief(grid.spec, grid.static, params.robot.radius_m)
    belief.boxes["box1"] = KnownBox("box1", (3.5, 1.5, 0.0), (0.4, 0.4))
    clock = PlanningClock()
    plan, outcome = spec.removal_in_fresh_world(
        scene, belief, "box1", (2.0, 1.5, 0.0), (3.5, 2.55), params, clock, 0, 60.0, (5.3, 1.5)
    )
    assert not isinstance(plan, str), plan
    assert outcome is not None and outcome.execution_s > 0
    assert clock.total_s > 0
    if outcome.success:
        assert math.dist(outcome.box_final[:2], (3.5, 2.55)) < 0.15


@pytest.mark.parametrize("tier", TIER_NAMES)
def test_snapshot_restore_replays_identically(tier: str) -> None:
    spec = tier_spec(tier)
    params = spec.effective_params(Params())
    scene = corridor()
    grid = rasterize_scene(scene, params.grid.resolution_m)
    social = social_cost_map(grid.static, params.grid.resolution_m, params.social)
    start, goal = (0.6, 1.5), (5.3, 1.5)
    with spec.build(scene, params, start, 3, False) as platform:
        runner = EpisodeRunner(
            scene, "removal", 3, platform, PROPOSER, grid, social, start, goal, tier
        )
        # As the oracle branches: at a decision, save; play on; restore; play again.
        detection = runner.advance()
        assert detection is not None and detection.box.name == "box1"
        snap = runner.snapshot()
        decision = RemovalStrategy().decide(detection, runner.context)

        def play() -> tuple:
            runner.apply(detection, decision)
            runner.advance()
            return (
                platform.world.time_s,
                runner.world.robot.pose(),
                runner.world.box_pose("box1"),
                runner.record.trajectory_xy_m,
                runner.record.removals,
            )

        first = play()
        runner.restore(snap)
        assert play() == first
        runner.discard(snap)


def test_unknown_tier_is_one_line() -> None:
    from namo_cli.errors import NamoInputError

    with pytest.raises(NamoInputError, match="unknown tier 'x' \\(known: "):
        tier_spec("x")


def test_a_platform_without_recovery_ends_where_one_with_it_goes_on() -> None:
    """Recovery is data on the platform, not a subclass: the same loop, switched off."""
    simple, realistic = (tier_spec(t) for t in ("simple", "realistic"))
    params = Params()
    scene = corridor()
    with simple.build(scene, params, (0.6, 1.5), 0, False) as p:
        assert p.recovery.max_replans == 0 and not p.recovery.recover_failed_removal
    rp = realistic.effective_params(params)
    with realistic.build(scene, rp, (0.6, 1.5), 0, False) as p:
        assert p.recovery.max_replans == rp.realistic.max_replans
        assert p.recovery.redecide_misplaced and p.recovery.recover_failed_removal
    assert dataclasses.is_dataclass(p.recovery)
