"""The pybullet world: one physics client built from a :class:`Scene` (DESIGN.md section 3).

The world is the scene in 3-D: a ground plane, the static rectangles (and a real map's
occupied cells) as fixed boxes, walls along the bounds ``[0, W] x [0, H]`` (the grid
treats off-map as wall; the world agrees), every movable box as a dynamic box, and the
holonomic robot (:mod:`namo_cli.sim.robot`). Time advances only through :meth:`World.step`
with the fixed step ``sim.time_step_s``; :attr:`World.time_s` is simulated time, the
execution time of the paper.

Friction: pybullet multiplies the two bodies' coefficients, so the ground has friction
1.0 and each box ``sim.box_friction``: the box-ground coefficient is then exactly
``sim.box_friction`` (the drag needs ``mu m g``, as ``../shared/notes/pybullet.md``
measured).

Every pybullet call names ``physicsClientId``, so worlds in one process are independent.
"""

from __future__ import annotations

import contextlib
import os
import sys
import warnings
from dataclasses import dataclass
from types import TracebackType
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pybullet as pb

from namo_cli.params import RobotParams, SimParams
from namo_cli.quiet import quiet_c_output
from namo_cli.scenes.scene import MovableBox, OccupancyImage, Scene

if TYPE_CHECKING:
    from namo_cli.sim.robot import HolonomicRobot, RobotSnapshot

STATIC_HEIGHT_M = 0.5
"""Height of static boxes and walls [m]; above the lidar plane and the robot."""
BOX_HEIGHT_M = 0.4
"""Default height of movable boxes [m] (the scene gives only their footprint)."""
WALL_THICKNESS_M = 0.2
"""Thickness of the bound walls, built outside ``[0, W] x [0, H]`` [m]."""
_MAX_CHILDREN = 256
"""Boxes per compound body when a real map's cells are built (keeps each body's tree small)."""


class Companion(Protocol):
    """What else lives in the world's time (people walking, :mod:`namo_cli.people`).

    It is advanced before every physics step, saved and restored with the world, and may
    hold the robot back (the robot's motion guard): the world counts that time apart, so
    a follower that waits is not taken for stuck.
    """

    def before_step(self, world: World) -> None:
        """Advance by one physics step ``world.sim.time_step_s``, the robot as it is now."""
        ...

    def sensed_discs(self) -> np.ndarray:
        """``(P, 3)`` rows ``(x [m], y [m], radius [m])`` the lidar sees (the people)."""
        ...

    @property
    def holding_robot(self) -> bool:
        """The robot's last command was cut back (it waits or slows for someone)."""
        ...

    def snapshot(self) -> Any:
        """Its state, to pair with :meth:`restore`."""
        ...

    def restore(self, state: Any) -> None:
        """Return to a snapshot (it can be restored again)."""
        ...


@dataclass(frozen=True)
class _Snapshot:
    """What :meth:`World.save_state` keeps beside pybullet's own state."""

    steps: int
    robot: RobotSnapshot | None
    held_steps: int = 0
    companion: Any = None


class World:
    """One pybullet physics client; a context manager.

    Attributes:
        client: The pybullet physics client id.
        sim: The simulation parameters it runs with.
        ground_id: Body id of the ground plane (-1 before :meth:`from_scene` builds it).
        static_ids: Body ids of static boxes, walls and map cells.
        box_ids: Scene box name -> body id of each movable box.
        robot: The holonomic robot, once built.
        companion: People walking in the world, or None (the default: nothing else moves).
    """

    def __init__(self, sim: SimParams, gui: bool = False) -> None:
        """Connect a physics client with gravity and the fixed step ``sim.time_step_s``.

        Args:
            sim: Simulation parameters.
            gui: Use ``p.GUI`` when a display exists (falls back to ``p.DIRECT`` with a
                warning otherwise).
        """
        mode = pb.DIRECT
        if gui:
            if os.environ.get("DISPLAY") or sys.platform in ("darwin", "win32"):
                mode = pb.GUI
            else:
                warnings.warn("no display: the pybullet world runs DIRECT", stacklevel=2)
        with quiet_c_output():
            self.client: int = pb.connect(mode)
        if self.client < 0:
            raise RuntimeError("pybullet could not connect a physics client")
        self.sim = sim
        self._gui = mode == pb.GUI
        self._closed = False
        self._steps = 0
        self._snapshots: dict[int, _Snapshot] = {}
        self.ground_id = -1
        self.static_ids: list[int] = []
        self.box_ids: dict[str, int] = {}
        self._box_names: dict[int, str] = {}
        self.robot: HolonomicRobot | None = None
        self.companion: Companion | None = None
        self._held_steps = 0
        pb.setGravity(0.0, 0.0, -9.81, physicsClientId=self.client)
        pb.setTimeStep(sim.time_step_s, physicsClientId=self.client)
        if mode == pb.GUI:
            pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=self.client)

    # ------------------------------------------------------------------ building

    @classmethod
    def from_scene(
        cls,
        scene: Scene,
        robot: RobotParams,
        sim: SimParams,
        gui: bool = False,
        *,
        start_pose: tuple[float, float, float] | None = None,
        box_height_m: float = BOX_HEIGHT_M,
    ) -> World:
        """Build the world of ``scene`` with the robot at ``start_pose``.

        Args:
            scene: Static rectangles, real-map cells, bounds and movable boxes.
            robot: Robot parameters (radius, speed, acceleration).
            sim: Simulation parameters (time step, friction, forces).
            gui: Open a GUI where a display exists.
            start_pose: Robot ``(x [m], y [m], yaw [rad])``; the start region's centre
                with yaw 0 when None.
            box_height_m: Height of the movable boxes [m].

        Returns:
            The world, with ``time_s == 0``.
        """
        from namo_cli.sim.robot import HolonomicRobot

        world = cls(sim, gui=gui)
        try:
            with quiet_c_output():
                world._build_ground()
                for rect in scene.static:
                    world._add_static_box(rect.x_min, rect.y_min, rect.x_max, rect.y_max)
                world._add_bound_walls(scene.width_m, scene.height_m)
                if scene.static_map is not None:
                    world._add_occupancy(scene.static_map)
                for box in scene.boxes:
                    world._add_movable_box(box, box_height_m)
                if start_pose is None:
                    cx, cy = scene.start_region.center
                    start_pose = (cx, cy, 0.0)
                world.robot = HolonomicRobot(
                    world.client, robot, sim, start_pose, ground_id=world.ground_id
                )
        except BaseException:
            world.close()
            raise
        return world

    def _build_ground(self) -> None:
        shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=self.client)
        self.ground_id = pb.createMultiBody(0.0, shape, physicsClientId=self.client)
        pb.changeDynamics(self.ground_id, -1, lateralFriction=1.0, physicsClientId=self.client)

    def _visual_box(self, half: list[float], rgba: list[float]) -> int:
        if not self._gui:
            return -1  # no renderer in DIRECT: skip the visual shapes
        return pb.createVisualShape(
            pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=self.client
        )

    def _add_static_box(self, x0: float, y0: float, x1: float, y1: float) -> int:
        half = [(x1 - x0) / 2.0, (y1 - y0) / 2.0, STATIC_HEIGHT_M / 2.0]
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        body = pb.createMultiBody(
            0.0,
            shape,
            self._visual_box(half, [0.4, 0.4, 0.4, 1.0]),
            basePosition=[(x0 + x1) / 2.0, (y0 + y1) / 2.0, STATIC_HEIGHT_M / 2.0],
            physicsClientId=self.client,
        )
        self.static_ids.append(body)
        return body

    def _add_bound_walls(self, width: float, height: float) -> None:
        t = WALL_THICKNESS_M
        self._add_static_box(-t, -t, 0.0, height + t)
        self._add_static_box(width, -t, width + t, height + t)
        self._add_static_box(0.0, -t, width, 0.0)
        self._add_static_box(0.0, height, width, height + t)

    def _add_occupancy(self, image: OccupancyImage) -> None:
        """A real map's occupied cells as compound fixed bodies of merged rectangles."""
        rects = occupied_rectangles(image.occupied)
        res = image.resolution_m
        for start in range(0, len(rects), _MAX_CHILDREN):
            chunk = rects[start : start + _MAX_CHILDREN]
            halves, centres = [], []
            for r0, r1, c0, c1 in chunk:
                halves.append([(c1 - c0) * res / 2.0, (r1 - r0) * res / 2.0, STATIC_HEIGHT_M / 2])
                centres.append(
                    [
                        image.origin_x_m + (c0 + c1) * res / 2.0,
                        image.origin_y_m + (r0 + r1) * res / 2.0,
                        STATIC_HEIGHT_M / 2.0,
                    ]
                )
            shape = pb.createCollisionShapeArray(
                shapeTypes=[pb.GEOM_BOX] * len(chunk),
                halfExtents=halves,
                collisionFramePositions=centres,
                physicsClientId=self.client,
            )
            body = pb.createMultiBody(0.0, shape, physicsClientId=self.client)
            self.static_ids.append(body)

    def _add_movable_box(self, box: MovableBox, height: float) -> int:
        if box.name in self.box_ids:
            raise ValueError(f"two movable boxes are named {box.name!r}")
        if box.outline_m is not None:
            # A polygon movable, simulated as its shape (convex pieces on fixed joints).
            from namo_cli.sim.shapes import create_polygon_body

            rgba = [0.2, 0.7, 0.2, 1.0] if self._gui else None
            body = create_polygon_body(self.client, box, height, self.sim.box_friction, rgba)
        else:
            half = [box.size_x_m / 2.0, box.size_y_m / 2.0, height / 2.0]
            shape = pb.createCollisionShape(
                pb.GEOM_BOX, halfExtents=half, physicsClientId=self.client
            )
            body = pb.createMultiBody(
                box.mass_kg,
                shape,
                self._visual_box(half, [0.2, 0.7, 0.2, 1.0]),
                basePosition=[box.x_m, box.y_m, height / 2.0],
                baseOrientation=pb.getQuaternionFromEuler([0.0, 0.0, box.yaw_rad]),
                physicsClientId=self.client,
            )
            pb.changeDynamics(
                body, -1, lateralFriction=self.sim.box_friction, physicsClientId=self.client
            )
        self.box_ids[box.name] = body
        self._box_names[body] = box.name
        return body

    # ------------------------------------------------------------------ running

    @property
    def time_s(self) -> float:
        """Simulated time since the world was built [s] (steps x ``sim.time_step_s``)."""
        return self._steps * self.sim.time_step_s

    @property
    def steps(self) -> int:
        """Physics steps taken since the world was built."""
        return self._steps

    @property
    def held_s(self) -> float:
        """Simulated time during which the companion held the robot back [s] (0 without)."""
        return self._held_steps * self.sim.time_step_s

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` fixed steps of ``sim.time_step_s`` (and the
        companion, when there is one, before each)."""
        companion = self.companion
        if companion is None:
            for _ in range(n):
                pb.stepSimulation(physicsClientId=self.client)
            self._steps += n
            return
        for _ in range(n):
            if companion.holding_robot:  # the command in force was cut back
                self._held_steps += 1
            companion.before_step(self)
            pb.stepSimulation(physicsClientId=self.client)
            self._steps += 1

    def box_pose(self, name: str) -> tuple[float, float, float]:
        """Pose ``(x [m], y [m], yaw [rad])`` of the movable box ``name``."""
        pos, orn = pb.getBasePositionAndOrientation(self.box_ids[name], physicsClientId=self.client)
        return (pos[0], pos[1], pb.getEulerFromQuaternion(orn)[2])

    def box_height(self, name: str) -> float:
        """Height of the centre of box ``name`` above the ground [m] (half its height at rest)."""
        pos, _ = pb.getBasePositionAndOrientation(self.box_ids[name], physicsClientId=self.client)
        return pos[2]

    def place_box(self, name: str, x: float, y: float, yaw: float) -> None:
        """Move box ``name`` to ``(x [m], y [m], yaw [rad])`` at rest (e.g. to set up a case)."""
        body = self.box_ids[name]
        pos, _ = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
        pb.resetBasePositionAndOrientation(
            body,
            [x, y, pos[2]],
            pb.getQuaternionFromEuler([0.0, 0.0, yaw]),
            physicsClientId=self.client,
        )
        pb.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=self.client)

    def box_name(self, body_id: int) -> str | None:
        """The scene name of a movable box's body id, None for any other body."""
        return self._box_names.get(body_id)

    # ------------------------------------------------------------------ states

    def save_state(self) -> int:
        """Save the physics state, the clock, and the robot's attachment and limiter.

        pybullet's ``saveState`` does not save constraints, nor can it know the
        robot's acceleration limiter; this method records both beside it, and
        :meth:`restore_state` re-creates them, so a restored world reruns identically.

        Returns:
            A state id for :meth:`restore_state`.
        """
        state_id = pb.saveState(physicsClientId=self.client)
        robot = self.robot.snapshot() if self.robot is not None else None
        companion = self.companion.snapshot() if self.companion is not None else None
        self._snapshots[state_id] = _Snapshot(self._steps, robot, self._held_steps, companion)
        return state_id

    def restore_state(self, state_id: int) -> None:
        """Restore a state from :meth:`save_state`.

        The pull attachment is a pybullet constraint, which ``restoreState`` neither saves
        nor removes: this method releases whatever the robot holds now and re-creates the
        attachment that existed at save time with the same frames, and restores the
        robot's acceleration limiter and the clock. Any controller state of your own (a
        path follower's PID integrator, a monitor's schedule) must be re-created by you.
        """
        snap = self._snapshots[state_id]
        if self.robot is not None:
            self.robot.release()
        pb.restoreState(stateId=state_id, physicsClientId=self.client)
        self._steps = snap.steps
        self._held_steps = snap.held_steps
        if self.robot is not None and snap.robot is not None:
            self.robot.restore(snap.robot)
        if self.companion is not None and snap.companion is not None:
            self.companion.restore(snap.companion)

    def discard_state(self, state_id: int) -> None:
        """Free a saved state's memory."""
        self._snapshots.pop(state_id, None)
        if not self._closed:
            pb.removeState(state_id, physicsClientId=self.client)

    # ------------------------------------------------------------------ lifetime

    @property
    def closed(self) -> bool:
        """True once :meth:`close` disconnected the client."""
        return self._closed

    def close(self) -> None:
        """Disconnect the physics client; calling it again does nothing."""
        if self._closed:
            return
        self._closed = True
        self._snapshots.clear()
        with quiet_c_output(), contextlib.suppress(pb.error):
            pb.disconnect(physicsClientId=self.client)

    def __enter__(self) -> World:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else f"t={self.time_s:.2f}s"
        return f"World(client={self.client}, boxes={list(self.box_ids)}, {state})"


def occupied_rectangles(occupied: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of a grid with few axis-aligned rectangles.

    Each row's runs of True are merged with identical runs of the rows above, so long
    walls become one rectangle each (a few hundred bodies instead of thousands of cells).

    Args:
        occupied: ``(H, W) bool``.

    Returns:
        ``(row_start, row_stop, col_start, col_stop)`` half-open index ranges.
    """
    occ = np.asarray(occupied, dtype=bool)
    done: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}  # (col_start, col_stop) -> row_start
    for i in range(occ.shape[0] + 1):
        runs: set[tuple[int, int]] = set()
        if i < occ.shape[0]:
            padded = np.concatenate(([False], occ[i], [False])).astype(np.int8)
            edges = np.flatnonzero(np.diff(padded))
            runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)}
        for run in list(open_runs):
            if run not in runs:
                done.append((open_runs.pop(run), i, run[0], run[1]))
        for run in runs:
            open_runs.setdefault(run, i)
    return sorted(done)
