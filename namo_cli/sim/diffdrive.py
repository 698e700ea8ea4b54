"""The realistic tier's base: a Jackal-sized differential drive (skid-steer), and its world.

Model choice. The base is the simple tier's joint-driven multibody (prismatic x, y and
a revolute yaw with velocity motors, :class:`~namo_cli.sim.robot.HolonomicRobot`)
driven under the unicycle constraint: it takes ``(v, omega)`` in its own frame and
sends the world velocity ``(v cos yaw, v sin yaw, omega)``, so it moves only along its
heading, turns in place, and pulls a box by reversing and turning with it. Skid-steer
wheel slip is modelled as a turning efficiency (only ``turn_efficiency`` of the
commanded yaw rate is achieved) and the velocity-command noise as slowly varying
factors on the executed ``v`` and ``omega`` (:class:`~namo_cli.sim.noise.OUProcess`).

Why not pybullet_data's Husky URDF: ``../shared/notes/pybullet.md`` measured that its
in-place turn reaches only 31-37 % of the commanded yaw rate (90 degrees took ~10 s),
that its real-time factor is 4-5x lower than the joint base's, and its URDF lacks
inertias; a pull also needs the gripper constraint on a link that moves, which the
joint base has and has been measured to track to 4 mm. The kinematic model keeps the
physics of the drag (the box is still pulled through a constraint against its
friction) and makes the slip a parameter instead of an accident of wheel contacts.

:class:`RealisticWorld` is the simple tier's :class:`~namo_cli.sim.world.World` with this
base and a contact log: every physics step it records contact onsets between the robot
(and the box it carries) and static bodies or other boxes.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet as pb

from namo_cli.params import Params, RealisticParams, RobotParams, SimParams
from namo_cli.quiet import quiet_c_output
from namo_cli.scenes.scene import Scene
from namo_cli.sim.noise import OUProcess
from namo_cli.sim.robot import HolonomicRobot, RobotSnapshot
from namo_cli.sim.world import World

#: Contact checks every this many physics steps (1/30 s at the default 1/60 s step).
CONTACT_PERIOD_STEPS = 2


def limit_command(
    v: float, omega: float, last: tuple[float, float], base: RealisticParams, dt_s: float
) -> tuple[float, float]:
    """``(v [m/s], omega [rad/s])`` capped at the base's speed and yaw rate and changed
    from ``last`` by at most its accelerations over ``dt_s`` [s]."""
    v = min(max(v, -base.speed_mps), base.speed_mps)
    omega = min(max(omega, -base.yaw_rate_radps), base.yaw_rate_radps)
    lv, lw = last
    dv, dw = base.accel_mps2 * dt_s, base.yaw_accel_radps2 * dt_s
    return min(max(v, lv - dv), lv + dv), min(max(omega, lw - dw), lw + dw)


@dataclass(frozen=True)
class DiffDriveSnapshot(RobotSnapshot):
    """The base's state beyond pybullet's: the ``(v, omega)`` limiter and command noise."""

    vw: tuple[float, float] = (0.0, 0.0)
    noise_state: Any = None


class DiffDriveRobot(HolonomicRobot):
    """A differential-drive base on the joint-driven body, commanded by ``(v, omega)``.

    Attributes:
        base: The realistic tier's parameters (limits, turning efficiency, noise).
        command_noise: Relative factors ``(e_v, e_omega)`` on the executed command.
    """

    def __init__(
        self,
        client: int,
        robot: RobotParams,
        sim: SimParams,
        pose: tuple[float, float, float],
        *,
        base: RealisticParams,
        command_rng: np.random.Generator,
        ground_id: int | None = None,
    ) -> None:
        self.base = base
        self._vw = (0.0, 0.0)
        sigma = np.full(2, base.command_noise)
        self.command_noise = OUProcess(sigma, base.command_noise_tau_s, command_rng)
        super().__init__(client, robot, sim, pose, ground_id=ground_id)

    @property
    def vw(self) -> tuple[float, float]:
        """The last ``(v [m/s], omega [rad/s])`` after the limits (before noise and slip)."""
        return self._vw

    def drive(self, v: float, omega: float, dt_s: float | None = None) -> tuple[float, float]:
        """Command forward speed ``v`` [m/s] (negative: reverse) and yaw rate ``omega`` [rad/s].

        Both are capped and rate-limited (``accel_mps2``, ``yaw_accel_radps2``); the base
        then executes them with the command noise and the skid-steer turning efficiency.

        Returns:
            The limited command ``(v, omega)``.
        """
        dt = self.sim.time_step_s if dt_s is None else dt_s
        b = self.base
        v, omega = limit_command(v, omega, self._vw, b, dt)
        self._vw = (v, omega)
        ev, ew = self.command_noise.advance(dt)
        v_exec = v * (1.0 + float(ev))
        w_exec = omega * b.turn_efficiency * (1.0 + float(ew))
        yaw = self.pose()[2]
        self._send(v_exec * math.cos(yaw), v_exec * math.sin(yaw), w_exec)
        if self.motion_guard is not None and v_exec != 0.0:
            # held back: the limiter continues from what the base was allowed to do
            along = self._last[0] * math.cos(yaw) + self._last[1] * math.sin(yaw)
            share = along / v_exec  # signed: the guard may have reversed it (backing away)
            self._vw = (v * min(share, 1.0), omega if self._last[2] != 0.0 else 0.0)
        return self._vw

    def stop(self) -> None:
        """Zero velocity at once (the limiter too)."""
        self._vw = (0.0, 0.0)
        super().stop()

    def snapshot(self) -> DiffDriveSnapshot:
        base = super().snapshot()
        return DiffDriveSnapshot(
            base.last_command,
            base.holding,
            base.grip_frame,
            self._vw,
            copy.deepcopy(self.command_noise),
        )

    def restore(self, snap: RobotSnapshot) -> None:
        super().restore(snap)
        if isinstance(snap, DiffDriveSnapshot):
            self._vw = snap.vw
            self.command_noise = copy.deepcopy(snap.noise_state)


@dataclass
class ContactLog:
    """Contacts of the robot (and the box it carries) with static bodies and other boxes.

    Attributes:
        events: One entry per contact onset: time, what touched what, penetration.
        contact_s: Simulated time spent in any contact [s].
    """

    events: list[dict[str, Any]] = field(default_factory=list)
    contact_s: float = 0.0
    _touching: set[tuple[str, str]] = field(default_factory=set)

    def summary(self) -> dict[str, Any]:
        """``n_collisions`` counts the robot's own contact onsets (with walls and boxes);
        the carried box's scrapes are listed and counted apart."""
        by_kind: dict[str, int] = {}
        for e in self.events:
            by_kind[e["kind"]] = by_kind.get(e["kind"], 0) + 1
        robot = sum(n for k, n in by_kind.items() if k.startswith("robot-"))
        return {
            "n_collisions": robot,
            "n_carried_contacts": len(self.events) - robot,
            "collisions_by_kind": by_kind,
            "contact_s": self.contact_s,
            "collisions": self.events,
        }


class RealisticWorld(World):
    """The pybullet world with the differential-drive base and a contact log."""

    def __init__(self, sim: SimParams, gui: bool = False) -> None:
        super().__init__(sim, gui)
        self.contacts = ContactLog()
        self._contact_snaps: dict[int, ContactLog] = {}

    @classmethod
    def build(
        cls,
        scene: Scene,
        params: Params,
        start_pose: tuple[float, float, float],
        command_rng: np.random.Generator,
        gui: bool = False,
    ) -> RealisticWorld:
        """The scene's world with a :class:`DiffDriveRobot` at ``start_pose``.

        Args:
            scene: The scene.
            params: Parameters whose robot section is the realistic base's
                (:func:`namo_cli.platforms.tiers.realistic_params`).
            start_pose: ``(x [m], y [m], yaw [rad])``.
            command_rng: The generator of the velocity-command noise.
            gui: Open a GUI where a display exists.
        """
        world = cls.from_scene(scene, params.robot, params.sim, gui, start_pose=start_pose)
        assert isinstance(world, RealisticWorld) and world.robot is not None
        # from_scene builds the holonomic base: swap it for the differential drive.
        with quiet_c_output():
            pb.removeBody(world.robot.body_id, physicsClientId=world.client)
            world.robot = DiffDriveRobot(
                world.client,
                params.robot,
                params.sim,
                start_pose,
                base=params.realistic,
                command_rng=command_rng,
                ground_id=world.ground_id,
            )
        return world

    @property
    def base(self) -> DiffDriveRobot:
        """The robot, typed as the differential drive."""
        assert isinstance(self.robot, DiffDriveRobot)
        return self.robot

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            super().step(1)
            if self.steps % CONTACT_PERIOD_STEPS == 0:
                self._check_contacts()

    def _name(self, body: int) -> tuple[str, str] | None:
        if body in self.static_ids:
            return ("static", f"static{self.static_ids.index(body)}")
        name = self.box_name(body)
        return None if name is None else ("box", name)

    def _check_contacts(self) -> None:
        robot = self.robot
        if robot is None:
            return
        held = robot.holding
        now: dict[tuple[str, str], tuple[str, float]] = {}
        pairs = [("robot", robot.body_id)]
        if held is not None:
            pairs.append(("carried", held))
        for who, body in pairs:
            for c in pb.getContactPoints(bodyA=body, physicsClientId=self.client):
                other = c[2]
                if other in (held, robot.body_id, self.ground_id):
                    continue
                named = self._name(other)
                if named is None:
                    continue
                key = (who, named[1])
                depth = -float(c[8])
                kind = f"{who}-{named[0]}"
                if key not in now or depth > now[key][1]:
                    now[key] = (kind, depth)
        log = self.contacts
        if now:
            log.contact_s += CONTACT_PERIOD_STEPS * self.sim.time_step_s
        for key, (kind, depth) in now.items():
            if key not in log._touching:
                log.events.append(
                    {
                        "t_s": round(self.time_s, 3),
                        "kind": kind,
                        "with": key[1],
                        "penetration_m": round(max(depth, 0.0), 4),
                    }
                )
        log._touching = set(now)

    def save_state(self) -> int:
        state_id = super().save_state()
        self._contact_snaps[state_id] = copy.deepcopy(self.contacts)
        return state_id

    def restore_state(self, state_id: int) -> None:
        super().restore_state(state_id)
        self.contacts = copy.deepcopy(self._contact_snaps[state_id])

    def discard_state(self, state_id: int) -> None:
        super().discard_state(state_id)
        self._contact_snaps.pop(state_id, None)
