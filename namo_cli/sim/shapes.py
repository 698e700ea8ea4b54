"""pybullet bodies for polygon movables: a convex prism, or fixed convex pieces of one.

A rectangle box stays a ``GEOM_BOX`` (:mod:`namo_cli.sim.world`); a polygon box
(:attr:`~namo_cli.scenes.scene.MovableBox.outline_m`) becomes an extruded prism:

* convex outline: one convex-hull mesh, ``createCollisionShape(GEOM_MESH, vertices=...)``
  with the outline at the bottom and top faces;
* concave outline: ear-clipping triangles merged into convex pieces (Hertel-Mehlhorn:
  drop every diagonal whose removal keeps both sides convex). Bullet simulates dynamic
  bodies with convex shapes only, hence the decomposition.

Every piece is a link on a fixed joint to a base of :data:`BASE_MASS_KG` without shape
at the box's pose frame (``x_m, y_m, yaw_rad``). pybullet reports and resets a base by
its inertial frame, so this keeps ``getBasePositionAndOrientation`` equal to the scene's
box pose (as for a ``GEOM_BOX``) while each piece's mass sits at its own area centroid
(the body's centre of mass is the polygon's). Measured here: a square prism built so
slides like the ``GEOM_BOX`` of the same size under the same push (5.63 m both, 2 s at
40 N); pybullet's hull margin puts its faces 1 mm out. Every call names
``physicsClientId``.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from namo_cli.scenes import polygon as poly
from namo_cli.scenes.scene import MovableBox

BASE_MASS_KG = 1e-3
"""Mass of the shapeless base that carries the pose frame [kg] (a massless base would
make pybullet fix the body in place)."""


def convex_pieces(outline: np.ndarray) -> list[np.ndarray]:
    """Convex polygons, counter-clockwise, that tile a simple polygon.

    Args:
        outline: ``(N, 2)`` vertices [m] of a simple polygon, either winding.

    Returns:
        One piece when the polygon is convex; otherwise at most ``N - 2`` pieces (each a
        ``(K, 2)`` array), fewer than the triangles wherever neighbours merge convexly.
    """
    ring = poly.drop_collinear(poly.counter_clockwise(poly.as_ring(outline)))
    if poly.is_convex(ring):
        return [ring]
    pieces = [list(t) for t in poly.triangulate(ring)]
    merged = True
    while merged:
        merged = False
        for a in range(len(pieces)):
            for b in range(a + 1, len(pieces)):
                union = _merge(pieces[a], pieces[b])
                if union is not None and poly.is_convex(ring[union]):
                    pieces[a] = union
                    del pieces[b]
                    merged = True
                    break
            if merged:
                break
    return [ring[p] for p in pieces]


def _merge(a: list[int], b: list[int]) -> list[int] | None:
    """The vertex cycle of pieces ``a`` and ``b`` joined along a shared edge (None if none).

    Both run counter-clockwise, so a shared edge ``i -> j`` in ``a`` is ``j -> i`` in ``b``.
    """
    for k in range(len(a)):
        i, j = a[k], a[(k + 1) % len(a)]
        for m in range(len(b)):
            if b[m] == j and b[(m + 1) % len(b)] == i:
                # a: ... i, j ...; b from i round to j without the shared edge.
                rest = [b[(m + 1 + t) % len(b)] for t in range(1, len(b) - 1)]
                return a[: k + 1] + rest + a[k + 1 :]
    return None


def prism_vertices(piece: np.ndarray, height_m: float) -> list[list[float]]:
    """The piece extruded over ``z in [-height_m / 2, height_m / 2]``: ``2K`` vertices [m]."""
    half = height_m / 2.0
    return [[float(x), float(y), z] for z in (-half, half) for x, y in piece]


def _visual(client: int, piece: np.ndarray, height_m: float, rgba: list[float]) -> int:
    """A triangle-mesh visual of the prism (GUI only: DIRECT has no renderer)."""
    k = len(piece)
    indices: list[int] = []
    for t in poly.triangulate(piece):
        indices += [int(t[0]), int(t[2]), int(t[1])]  # bottom, facing down
        indices += [int(t[0]) + k, int(t[1]) + k, int(t[2]) + k]  # top, facing up
    for i in range(k):
        j = (i + 1) % k
        indices += [i, j, j + k, i, j + k, i + k]
    return pb.createVisualShape(
        pb.GEOM_MESH,
        vertices=prism_vertices(piece, height_m),
        indices=indices,
        rgbaColor=rgba,
        physicsClientId=client,
    )


def create_polygon_body(
    client: int,
    box: MovableBox,
    height_m: float,
    friction: float,
    rgba: list[float] | None = None,
) -> int:
    """A dynamic pybullet body for a polygon movable, resting on the ground.

    Args:
        client: The pybullet physics client id.
        box: A polygon box (``box.outline_m`` set) at its scene pose.
        height_m: Height of the prism [m].
        friction: Lateral friction coefficient of every piece.
        rgba: Colour of a visual shape; None builds none (DIRECT mode).

    Returns:
        The body id.

    Raises:
        ValueError: ``box`` is a rectangle.
    """
    if box.outline_m is None:
        raise ValueError(f"box {box.name!r} is a rectangle: build it as GEOM_BOX")
    outline = np.asarray(box.outline_m, dtype=float)
    pieces = convex_pieces(outline)
    areas = np.array([poly.signed_area(p) for p in pieces])
    masses = box.mass_kg * areas / areas.sum()
    n_links = len(pieces)
    body = pb.createMultiBody(
        baseMass=BASE_MASS_KG,
        baseCollisionShapeIndex=-1,
        baseVisualShapeIndex=-1,
        basePosition=[box.x_m, box.y_m, height_m / 2.0],
        baseOrientation=pb.getQuaternionFromEuler([0.0, 0.0, box.yaw_rad]),
        linkMasses=[float(m) for m in masses],
        linkCollisionShapeIndices=[
            pb.createCollisionShape(
                pb.GEOM_MESH, vertices=prism_vertices(p, height_m), physicsClientId=client
            )
            for p in pieces
        ],
        linkVisualShapeIndices=[
            _visual(client, p, height_m, rgba) if rgba is not None else -1 for p in pieces
        ],
        linkPositions=[[0.0, 0.0, 0.0]] * n_links,
        linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * n_links,
        linkInertialFramePositions=[[*poly.polygon_centroid(p), 0.0] for p in pieces],
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * n_links,
        linkParentIndices=[0] * n_links,
        linkJointTypes=[pb.JOINT_FIXED] * n_links,
        linkJointAxis=[[0.0, 0.0, 1.0]] * n_links,
        physicsClientId=client,
    )
    for link in range(-1, n_links):
        pb.changeDynamics(body, link, lateralFriction=friction, physicsClientId=client)
    return body
