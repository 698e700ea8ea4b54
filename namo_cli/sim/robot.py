"""The holonomic base and its pull gripper (paper IV-A.1: a PR2, whose base is omnidirectional).

The base is one multibody on a fixed base at the world origin with three links: a
prismatic joint along world x, a prismatic joint along world y, and a revolute joint
about z carrying the robot's cylinder. The joint positions are therefore the robot's
world pose ``(x, y, yaw)``, and velocity motors on the three joints drive it; notes
(``../shared/notes/pybullet.md``) measured that this tracks a pull to 4 mm at 1/60 s,
where a free body driven by ``resetBaseVelocity`` stalls. The cylinder has friction 0
(at friction 1 it tilts or flips), floats 2 mm above the ground and does not collide
with it.

The gripper is the paper's Load/Unload: a ``JOINT_PRISMATIC`` constraint with axis z
between the robot's yaw link and the box, made from their current relative pose, so the
box follows the robot in x, y and yaw but stays free to rest on the ground (a fixed joint
would let the robot carry or lean on it). Its force is ``sim.grip_max_force_n``: below
``mu m g`` the drag fails, as a real grasp would slip.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import pybullet as pb

from namo_cli.params import RobotParams, SimParams

ROBOT_COLLISION_GROUP = 1 << 6
"""Collision-filter group bit of the robot's cylinder; the lidar's ray mask leaves it out.

Bullet's own groups use bits 0-5 (dynamic 1, static 2, ...); every default mask includes
bit 6, so the robot still collides with everything else."""
JOINT_X, JOINT_Y, JOINT_YAW = 0, 1, 2
_JOINTS = [JOINT_X, JOINT_Y, JOINT_YAW]
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


#: ``(vx, vy, wz) -> (vx, vy, wz)``: the world-frame velocity the base may execute.
MotionGuard = Callable[[float, float, float], tuple[float, float, float]]


def wrap_angle(a: float) -> float:
    """An angle wrapped to ``[-pi, pi)`` [rad]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class RobotSnapshot:
    """The robot's state that pybullet's ``saveState`` does not keep."""

    last_command: tuple[float, float, float]
    holding: int | None
    grip_frame: tuple[tuple[float, float, float], tuple[float, float, float, float]] | None


class HolonomicRobot:
    """A disc robot driven by world-frame velocity commands, with a pull gripper.

    Attributes:
        client: The pybullet client.
        body_id: The robot's multibody id.
        link: The link that carries the cylinder (the yaw link), where boxes attach.
        params: Robot parameters.
        sim: Simulation parameters.
    """

    def __init__(
        self,
        client: int,
        robot: RobotParams,
        sim: SimParams,
        pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        *,
        ground_id: int | None = None,
        height_m: float = 0.3,
        mass_kg: float = 50.0,
        lift_m: float = 0.002,
    ) -> None:
        """Create the base in ``client`` at ``pose``.

        Args:
            client: pybullet physics client id.
            robot: Radius, speed cap, acceleration and yaw-rate limits.
            sim: Motor and grip forces, time step.
            pose: Start ``(x [m], y [m], yaw [rad])``.
            ground_id: The ground body, with which the cylinder must not collide.
            height_m: Cylinder height [m].
            mass_kg: Mass of the yaw link [kg]; the two slider links weigh 1 kg each.
            lift_m: Gap between the cylinder and the ground [m].
        """
        self.client = client
        self.params = robot
        self.sim = sim
        self.height_m = height_m
        cylinder = pb.createCollisionShape(
            pb.GEOM_CYLINDER, radius=robot.radius_m, height=height_m, physicsClientId=client
        )
        visual = -1
        if pb.getConnectionInfo(physicsClientId=client)["connectionMethod"] == pb.GUI:
            visual = pb.createVisualShape(
                pb.GEOM_CYLINDER,
                radius=robot.radius_m,
                length=height_m,
                rgbaColor=[0.2, 0.3, 0.9, 1.0],
                physicsClientId=client,
            )
        self.body_id: int = pb.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=-1,
            basePosition=[0.0, 0.0, 0.0],
            linkMasses=[1.0, 1.0, mass_kg],
            linkCollisionShapeIndices=[-1, -1, cylinder],
            linkVisualShapeIndices=[-1, -1, visual],
            linkPositions=[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, lift_m + height_m / 2]],
            linkOrientations=[_IDENTITY] * 3,
            # inertial frame = link frame, so constraint frames are link frames
            linkInertialFramePositions=[[0.0, 0.0, 0.0]] * 3,
            linkInertialFrameOrientations=[_IDENTITY] * 3,
            linkParentIndices=[0, 1, 2],
            linkJointTypes=[pb.JOINT_PRISMATIC, pb.JOINT_PRISMATIC, pb.JOINT_REVOLUTE],
            linkJointAxis=[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            physicsClientId=client,
        )
        self.link = JOINT_YAW
        pb.changeDynamics(
            self.body_id,
            self.link,
            lateralFriction=0.0,
            spinningFriction=0.0,
            rollingFriction=0.0,
            physicsClientId=client,
        )
        for j in _JOINTS:
            pb.changeDynamics(
                self.body_id, j, linearDamping=0.0, angularDamping=0.0, physicsClientId=client
            )
        pb.setCollisionFilterGroupMask(
            self.body_id, self.link, ROBOT_COLLISION_GROUP, -1, physicsClientId=client
        )
        if ground_id is not None and ground_id >= 0:
            pb.setCollisionFilterPair(
                self.body_id, ground_id, self.link, -1, 0, physicsClientId=client
            )
        self._last = (0.0, 0.0, 0.0)
        #: Cuts a velocity back before it reaches the motors (people nearby); None = off.
        self.motion_guard: MotionGuard | None = None
        self._holding: int | None = None
        self._constraint: int | None = None
        self._grip_frame: (
            tuple[tuple[float, float, float], tuple[float, float, float, float]] | None
        ) = None
        self.teleport(*pose)

    # ------------------------------------------------------------------ state

    def pose(self) -> tuple[float, float, float]:
        """``(x [m], y [m], yaw [rad])``, yaw wrapped to ``[-pi, pi)``."""
        s = pb.getJointStates(self.body_id, _JOINTS, physicsClientId=self.client)
        return (s[0][0], s[1][0], wrap_angle(s[2][0]))

    def velocity(self) -> tuple[float, float, float]:
        """World-frame ``(vx [m/s], vy [m/s], wz [rad/s])``."""
        s = pb.getJointStates(self.body_id, _JOINTS, physicsClientId=self.client)
        return (s[0][1], s[1][1], s[2][1])

    def state(self) -> tuple[float, float, float, float, float, float]:
        """Pose and velocity in one engine call: ``(x, y, yaw, vx, vy, wz)``."""
        s = pb.getJointStates(self.body_id, _JOINTS, physicsClientId=self.client)
        return (s[0][0], s[1][0], wrap_angle(s[2][0]), s[0][1], s[1][1], s[2][1])

    @property
    def last_command(self) -> tuple[float, float, float]:
        """The last velocity sent to the motors, after the limits (the limiter's state)."""
        return self._last

    # ------------------------------------------------------------------ motion

    def contact_normals(self) -> list[tuple[float, float]]:
        """Horizontal unit normals of what the base touches now (walls, boxes it is not
        holding), each pointing from the obstacle towards the base, as the last physics
        step left them: a command into one of them slides along it."""
        out = []
        for c in pb.getContactPoints(
            bodyA=self.body_id, linkIndexA=self.link, physicsClientId=self.client
        ):
            nx, ny = c[7][0], c[7][1]
            norm = math.hypot(nx, ny)
            if norm > 0.5 and c[8] < 1e-3 and c[2] != self._holding:
                out.append((nx / norm, ny / norm))
        return out

    def command(
        self, vx: float, vy: float, wz: float, dt_s: float | None = None
    ) -> tuple[float, float, float]:
        """Send a world-frame velocity command through the speed cap and acceleration limit.

        The linear speed is capped at ``robot.speed_mps`` and the yaw rate at
        ``robot.yaw_rate_radps``; the linear velocity then changes from the last command
        by at most ``robot.accel_mps2 * dt_s`` (as a vector, so the direction turns
        smoothly too).

        Args:
            vx, vy: Desired world-frame velocity [m/s].
            wz: Desired yaw rate [rad/s].
            dt_s: Time until the next command [s]; one physics step when None.

        Returns:
            The velocity actually sent ``(vx, vy, wz)``.
        """
        dt = self.sim.time_step_s if dt_s is None else dt_s
        cap = self.params.speed_mps
        speed = math.hypot(vx, vy)
        if speed > cap:
            vx, vy = vx * cap / speed, vy * cap / speed
        wmax = self.params.yaw_rate_radps
        wz = min(max(wz, -wmax), wmax)
        dvx, dvy = vx - self._last[0], vy - self._last[1]
        dv = math.hypot(dvx, dvy)
        dv_max = self.params.accel_mps2 * dt
        if dv > dv_max:
            vx = self._last[0] + dvx * dv_max / dv
            vy = self._last[1] + dvy * dv_max / dv
        self._send(vx, vy, wz)
        return self._last

    def _send(self, vx: float, vy: float, wz: float) -> None:
        if self.motion_guard is not None:
            vx, vy, wz = self.motion_guard(vx, vy, wz)
        force = self.sim.base_max_force_n
        pb.setJointMotorControlArray(
            self.body_id,
            _JOINTS,
            pb.VELOCITY_CONTROL,
            targetVelocities=[vx, vy, wz],
            forces=[force, force, force],
            physicsClientId=self.client,
        )
        self._last = (vx, vy, wz)

    def stop(self) -> None:
        """Set a zero velocity target at once, bypassing the limiter (the base holds still)."""
        self._send(0.0, 0.0, 0.0)

    def reset_controller(self, last_command: tuple[float, float, float] | None = None) -> None:
        """Reset the acceleration limiter, e.g. after an external state change.

        Args:
            last_command: The limiter's new last command; the measured velocity when None,
                so the next command continues from what the base actually does.
        """
        self._last = self.velocity() if last_command is None else last_command

    def teleport(self, x: float, y: float, yaw: float) -> None:
        """Put the robot at ``(x [m], y [m], yaw [rad])`` at rest; a held box moves along."""
        for j, q in zip(_JOINTS, (x, y, yaw), strict=True):
            pb.resetJointState(self.body_id, j, q, targetVelocity=0.0, physicsClientId=self.client)
        self.stop()
        if self._holding is not None and self._grip_frame is not None:
            link_pos, link_orn = self._link_pose()
            pos, orn = pb.multiplyTransforms(link_pos, link_orn, *self._grip_frame)
            pb.resetBasePositionAndOrientation(self._holding, pos, orn, physicsClientId=self.client)
            pb.resetBaseVelocity(
                self._holding, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=self.client
            )

    def arm_motion(self, step: Callable[[int], None]) -> float:
        """Simulate one load or unload arm motion: ``sim.arm_motion_s`` with the base still.

        Args:
            step: Advances the world by n physics steps (``World.step``).

        Returns:
            The simulated time it took [s].
        """
        self.stop()
        n = round(self.sim.arm_motion_s / self.sim.time_step_s)
        step(n)
        return n * self.sim.time_step_s

    # ------------------------------------------------------------------ gripper

    @property
    def holding(self) -> int | None:
        """Body id of the attached box, or None."""
        return self._holding

    def _link_pose(
        self,
    ) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        ls = pb.getLinkState(
            self.body_id, self.link, computeForwardKinematics=True, physicsClientId=self.client
        )
        return ls[4], ls[5]

    def attach(self, box_id: int) -> None:
        """Grip ``box_id`` where it is now (Load's effect; call :meth:`arm_motion` for its time).

        The box keeps its current pose relative to the robot's yaw link (no snap); the
        constraint leaves the box free along z, so it stays on the ground.

        Raises:
            RuntimeError: The robot already holds a box.
        """
        if self._holding is not None:
            raise RuntimeError(f"the robot already holds body {self._holding}")
        link_pos, link_orn = self._link_pose()
        box_pos, box_orn = pb.getBasePositionAndOrientation(box_id, physicsClientId=self.client)
        inv_pos, inv_orn = pb.invertTransform(link_pos, link_orn)
        frame = pb.multiplyTransforms(inv_pos, inv_orn, box_pos, box_orn)
        self._make_constraint(box_id, (tuple(frame[0]), tuple(frame[1])))

    def _make_constraint(
        self,
        box_id: int,
        frame: tuple[tuple[float, float, float], tuple[float, float, float, float]],
    ) -> None:
        cid = pb.createConstraint(
            self.body_id,
            self.link,
            box_id,
            -1,
            pb.JOINT_PRISMATIC,
            [0.0, 0.0, 1.0],
            parentFramePosition=frame[0],
            childFramePosition=[0.0, 0.0, 0.0],
            parentFrameOrientation=frame[1],
            childFrameOrientation=_IDENTITY,
            physicsClientId=self.client,
        )
        # the default maxForce (500 N) would hold any box: make the grip as weak as set
        pb.changeConstraint(cid, maxForce=self.sim.grip_max_force_n, physicsClientId=self.client)
        self._constraint = cid
        self._holding = box_id
        self._grip_frame = frame

    def release(self) -> None:
        """Let go of the held box (Unload's effect); nothing happens when holding none."""
        if self._constraint is not None:
            pb.removeConstraint(self._constraint, physicsClientId=self.client)
        self._constraint = None
        self._holding = None
        self._grip_frame = None

    # ------------------------------------------------------------------ save / restore

    def snapshot(self) -> RobotSnapshot:
        """What pybullet's ``saveState`` misses: the limiter and the attachment."""
        return RobotSnapshot(self._last, self._holding, self._grip_frame)

    def restore(self, snap: RobotSnapshot) -> None:
        """Re-create a :meth:`snapshot`'s attachment (same frames) and limiter state."""
        self.release()
        if snap.holding is not None and snap.grip_frame is not None:
            self._make_constraint(snap.holding, snap.grip_frame)
        # motor targets are not part of pybullet's saved state either
        self._send(*snap.last_command)
