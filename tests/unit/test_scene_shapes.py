"""pybullet bodies of polygon movables: pose frame, shape, and physics like a box's."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pybullet as pb
import pytest

from namo_cli.scenes.scene import MovableBox
from namo_cli.sim.shapes import create_polygon_body

H = 0.4


@pytest.fixture
def client() -> Iterator[int]:
    cid = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -9.81, physicsClientId=cid)
    pb.setTimeStep(1 / 240, physicsClientId=cid)
    ground = pb.createMultiBody(
        0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid), physicsClientId=cid
    )
    pb.changeDynamics(ground, -1, lateralFriction=1.0, physicsClientId=cid)
    yield cid
    pb.disconnect(cid)


def settle(cid: int, steps: int = 240) -> None:
    for _ in range(steps):
        pb.stepSimulation(physicsClientId=cid)


def pose(cid: int, body: int) -> tuple[float, float, float]:
    pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
    return pos[0], pos[1], pb.getEulerFromQuaternion(orn)[2]


def ray_hit(cid: int, a: list[float], b: list[float]) -> tuple[int, np.ndarray]:
    hit = pb.rayTest(a, b, physicsClientId=cid)[0]
    return hit[0], np.asarray(hit[3])


def test_the_body_rests_at_the_scene_pose(client: int) -> None:
    box = MovableBox.from_polygon("tri", [[1.0, 1.0], [1.6, 1.1], [1.2, 1.7]])
    body = create_polygon_body(client, box, H, friction=0.5)
    settle(client)
    x, y, yaw = pose(client, body)
    assert (x, y, yaw) == pytest.approx((box.x_m, box.y_m, box.yaw_rad), abs=2e-3)
    z = pb.getBasePositionAndOrientation(body, physicsClientId=client)[0][2]
    assert z == pytest.approx(H / 2, abs=3e-3)  # pybullet's hull margin: about 1 mm
    info = pb.getDynamicsInfo(body, 0, physicsClientId=client)
    assert info[0] == pytest.approx(5.0)


def test_a_concave_body_keeps_its_notch_open(client: int) -> None:
    l_shape = [[3.0, 0.8], [3.6, 0.8], [3.6, 1.0], [3.2, 1.0], [3.2, 1.4], [3.0, 1.4]]
    box = MovableBox.from_polygon("L", l_shape)
    body = create_polygon_body(client, box, H, friction=0.5)
    assert pb.getNumJoints(body, physicsClientId=client) == 2  # two convex pieces
    settle(client, 60)
    # A ray down through the notch (x 3.4) meets the short leg's top face at y 1.0; one
    # at x 3.1 meets the long leg at y 1.4.
    hit, at = ray_hit(client, [3.4, 2.0, 0.2], [3.4, 0.0, 0.2])
    assert hit == body and at[1] == pytest.approx(1.0, abs=3e-3)
    hit, at = ray_hit(client, [3.1, 2.0, 0.2], [3.1, 0.0, 0.2])
    assert hit == body and at[1] == pytest.approx(1.4, abs=3e-3)


def test_a_square_prism_slides_like_the_box_of_its_size(client: int) -> None:
    square = MovableBox.from_outline(
        "sq", 0.0, 2.0, 0.0, [[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]]
    )
    prism = create_polygon_body(client, square, H, friction=0.5)
    shape = pb.createCollisionShape(
        pb.GEOM_BOX, halfExtents=[0.2, 0.2, H / 2], physicsClientId=client
    )
    box = pb.createMultiBody(5.0, shape, basePosition=[0.0, 0.0, H / 2], physicsClientId=client)
    pb.changeDynamics(box, -1, lateralFriction=0.5, physicsClientId=client)
    settle(client)
    start = {b: pose(client, b)[0] for b in (prism, box)}
    for _ in range(480):
        for b in (prism, box):
            at = pb.getBasePositionAndOrientation(b, physicsClientId=client)[0]
            pb.applyExternalForce(
                b, -1, [40.0, 0.0, 0.0], at, pb.WORLD_FRAME, physicsClientId=client
            )
        pb.stepSimulation(physicsClientId=client)
    moved = {b: pose(client, b)[0] - start[b] for b in (prism, box)}
    assert moved[box] > 1.0
    assert moved[prism] == pytest.approx(moved[box], rel=0.05)


def test_a_rectangle_is_not_built_here(client: int) -> None:
    with pytest.raises(ValueError, match="GEOM_BOX"):
        create_polygon_body(client, MovableBox("b", 1.0, 1.0, 0.4, 0.4), H, friction=0.5)
