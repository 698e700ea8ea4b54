"""The pybullet world: building, independence, bounds, clock, save/restore, quiet stdout."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from namo_cli.params import RobotParams, SimParams
from namo_cli.scenes.scene import MovableBox, OccupancyImage, Rect, Scene
from namo_cli.sim.world import World, occupied_rectangles

ROBOT = RobotParams()
SIM = SimParams()


def _scene(**kw: object) -> Scene:
    base: dict[str, object] = {
        "name": "tiny",
        "kind": "custom",
        "width_m": 4.0,
        "height_m": 3.0,
        "start_region": Rect(0.3, 0.3, 1.0, 1.0),
        "goal_region": Rect(3.0, 2.0, 3.7, 2.7),
        "static": (Rect(2.0, 2.0, 2.5, 3.0),),
        "boxes": (MovableBox("b1", 1.7, 1.0, 0.4, 0.3, 0.3, 5.0),),
    }
    base.update(kw)
    return Scene(**base)  # type: ignore[arg-type]


def _connected(client: int) -> bool:
    return bool(pb.getConnectionInfo(physicsClientId=client)["isConnected"])


def test_world_builds_the_scene_and_closes() -> None:
    with World.from_scene(_scene(), ROBOT, SIM, start_pose=(0.6, 0.7, 0.2)) as world:
        client = world.client
        assert _connected(client)
        assert set(world.box_ids) == {"b1"}
        x, y, yaw = world.box_pose("b1")
        assert (x, y, yaw) == pytest.approx((1.7, 1.0, 0.3), abs=1e-6)
        assert world.box_height("b1") == pytest.approx(0.2, abs=1e-6)
        assert world.robot is not None
        assert world.robot.pose() == pytest.approx((0.6, 0.7, 0.2))
        assert world.box_name(world.box_ids["b1"]) == "b1"
        assert world.box_name(world.ground_id) is None
        # 1 static rectangle + 4 bound walls
        assert len(world.static_ids) == 5
    assert world.closed
    assert not _connected(client)
    world.close()  # idempotent


def test_default_start_is_the_start_region_centre() -> None:
    with World.from_scene(_scene(), ROBOT, SIM) as world:
        assert world.robot is not None
        assert world.robot.pose() == pytest.approx((0.65, 0.65, 0.0))


def test_two_worlds_are_independent() -> None:
    with (
        World.from_scene(_scene(), ROBOT, SIM) as a,
        World.from_scene(_scene(), ROBOT, SIM) as b,
    ):
        assert a.client != b.client
        a.place_box("b1", 3.0, 1.0, 0.0)
        a.step(6)
        assert a.time_s == pytest.approx(0.1)
        assert b.time_s == 0.0
        assert b.box_pose("b1")[0] == pytest.approx(1.7, abs=1e-6)
        a.close()
        b.step(3)  # still alive after the other closed
        assert b.box_pose("b1")[0] == pytest.approx(1.7, abs=1e-3)


def test_box_rests_on_the_ground_with_its_friction() -> None:
    with World.from_scene(_scene(), ROBOT, SIM) as world:
        world.step(60)
        assert world.box_pose("b1")[:2] == pytest.approx((1.7, 1.0), abs=2e-3)
        assert world.box_height("b1") == pytest.approx(0.2, abs=2e-3)
        friction = pb.getDynamicsInfo(world.box_ids["b1"], -1, physicsClientId=world.client)[1]
        assert friction == SIM.box_friction


def test_bounds_are_walls() -> None:
    scene = _scene(static=(), boxes=())
    with World.from_scene(scene, ROBOT, SIM, start_pose=(0.6, 1.5, 0.0)) as world:
        robot = world.robot
        assert robot is not None
        for _ in range(150):  # 2.5 s at up to 0.5 m/s towards x < 0
            robot.command(-0.5, 0.0, 0.0)
            world.step()
        assert robot.pose()[0] == pytest.approx(ROBOT.radius_m, abs=5e-3)


def test_save_restore_gives_an_identical_rerun_with_the_attachment() -> None:
    with World.from_scene(_scene(), ROBOT, SIM, start_pose=(1.2, 1.0, 0.3)) as world:
        robot = world.robot
        assert robot is not None
        world.place_box("b1", 1.2 + 0.5 * np.cos(0.3), 1.0 + 0.5 * np.sin(0.3), 0.3)
        robot.attach(world.box_ids["b1"])

        def run() -> np.ndarray:
            out = []
            for k in range(90):
                robot.command(-0.4, 0.2 * np.sin(k / 15.0), 0.5)
                world.step()
                out.append((*robot.pose(), *world.box_pose("b1")))
            return np.array(out)

        for _ in range(10):
            robot.command(-0.4, 0.0, 0.0)
            world.step()
        state = world.save_state()
        t_saved = world.time_s
        first = run()
        robot.release()  # a different later history must not leak into the rerun
        world.restore_state(state)
        assert world.time_s == t_saved
        assert robot.holding == world.box_ids["b1"]
        second = run()
        np.testing.assert_array_equal(first, second)
        # the box really moved with the robot (the rerun is not trivially still)
        assert np.ptp(first[:, 3]) > 0.2
        world.discard_state(state)


def test_restore_removes_an_attachment_made_after_the_save() -> None:
    with World.from_scene(_scene(), ROBOT, SIM, start_pose=(1.25, 1.0, 0.0)) as world:
        robot = world.robot
        assert robot is not None
        state = world.save_state()
        robot.attach(world.box_ids["b1"])
        world.restore_state(state)
        assert robot.holding is None
        assert pb.getNumConstraints(physicsClientId=world.client) == 0


def test_occupied_rectangles_cover_the_cells_exactly() -> None:
    rng = np.random.default_rng(3)
    occ = rng.random((23, 31)) < 0.3
    occ[5, :] = True  # a long wall is one rectangle
    rects = occupied_rectangles(occ)
    cover = np.zeros(occ.shape, dtype=int)
    for r0, r1, c0, c1 in rects:
        cover[r0:r1, c0:c1] += 1
    np.testing.assert_array_equal(cover, occ.astype(int))
    assert (5, 6, 0, 31) in rects


def test_real_map_cells_become_obstacles() -> None:
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 20:24] = True  # a wall at x in [1.0, 1.2] (0.05 m cells)
    image = OccupancyImage(occ, 0.05, 0.0, 0.0, "test")
    scene = _scene(static=(), boxes=(), width_m=2.0, height_m=2.0, static_map=image)
    with World.from_scene(scene, ROBOT, SIM, start_pose=(0.5, 1.0, 0.0)) as world:
        hit = pb.rayTest([0.5, 1.0, 0.2], [1.9, 1.0, 0.2], physicsClientId=world.client)[0]
        assert hit[0] in world.static_ids
        assert hit[3][0] == pytest.approx(1.0, abs=1e-6)
