"""The realistic tier's noise sources and the robot's estimated state (paper IV-B, V).

The paper's Gazebo runs add "sensor noise and action uncertainty", and its conclusion
names what broke: localisation error (collisions, failed loads) and a carried box
falling off. Each source here is one parameter of ``params.realistic`` (0 switches it
off) and draws from its own generator, all spawned from one seed sequence of
``(params.seed, scene, episode seed)``: an episode is reproducible, and switching one
source on or off leaves the draws of the others unchanged.

* **lidar range noise**: Gaussian on each range, clipped to ``[0, max range]``.
* **localisation**: estimate = true pose + error. The error is a drift (an
  Ornstein-Uhlenbeck process per axis: a bounded random walk with a stationary std and a
  correlation time, as a scan-matching localiser keeps its error bounded) plus a white
  jitter, refreshed ``localisation_rate_hz`` times a second and held in between
  (odometry carries the estimate along with the true motion).
* **box-pose estimate**: the box as the robot sees it relative to itself, placed in its
  *estimated* frame (so a localisation error moves the box estimate too), plus Gaussian
  noise (the paper's ARTag).
* **velocity-command noise**: :class:`OUProcess` factors on the executed ``(v, omega)``,
  applied by the base (:mod:`namo_cli.sim.diffdrive`).
* **load failure**: a Bernoulli draw per load attempt; **in-transit slip**: one per pull,
  slipping at a uniform share of the pull. ``forced_load_failures`` / ``forced_slips``
  make the first attempts fail or slip deterministically (tests, demonstrations).

The robot acts on :class:`Perception`, never on the true state: the followers read
:meth:`Perception.pose`, the episode scans through :meth:`Perception.scan`, grasps are
planned on :meth:`Perception.box_estimate`.
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from dataclasses import dataclass, field

import numpy as np

from namo_cli.params import RealisticParams, SensingParams
from namo_cli.sim.lidar import LidarScan, scan
from namo_cli.sim.robot import wrap_angle
from namo_cli.sim.world import World

#: The independent streams, in spawn order (appending keeps the existing ones stable).
STREAMS: tuple[str, ...] = ("lidar", "localisation", "box", "command", "load", "slip")
_TIER_TAG = 7  # keeps the realistic streams apart from any other use of the same seeds


#: The parameters that switch a noise source on (0 = off), in ``params.realistic``.
NOISE_FIELDS: tuple[str, ...] = (
    "lidar_range_std_m",
    "localisation_drift_m",
    "localisation_drift_rad",
    "localisation_jitter_m",
    "localisation_jitter_rad",
    "box_pose_std_m",
    "box_yaw_std_rad",
    "command_noise",
    "load_failure_prob",
    "slip_prob",
)


def silenced(params: RealisticParams, **keep: float) -> RealisticParams:
    """``params`` with every noise source off, except those given in ``keep``.

    E.g. ``silenced(p, lidar_range_std_m=0.02)``: the lidar noise alone (an ablation).
    """
    unknown = set(keep) - set(NOISE_FIELDS)
    if unknown:
        raise ValueError(f"not noise parameters: {sorted(unknown)}")
    return dataclasses.replace(params, **{**dict.fromkeys(NOISE_FIELDS, 0.0), **keep})


def noise_generators(
    master_seed: int, scene_name: str, episode_seed: int
) -> dict[str, np.random.Generator]:
    """One generator per noise source, a stable function of the three seeds."""
    seq = np.random.SeedSequence(
        [master_seed, zlib.crc32(scene_name.encode()), episode_seed, _TIER_TAG]
    )
    return {
        name: np.random.default_rng(child)
        for name, child in zip(STREAMS, seq.spawn(len(STREAMS)), strict=True)
    }


@dataclass
class OUProcess:
    """A vector Ornstein-Uhlenbeck process with stationary std ``sigma`` and time ``tau_s``.

    Exact discretisation: ``x' = x e^(-dt/tau) + sigma sqrt(1 - e^(-2 dt/tau)) N(0, 1)``,
    started from the stationary law. A zero ``sigma`` stays at zero and draws nothing.
    """

    sigma: np.ndarray
    tau_s: float
    rng: np.random.Generator
    state: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.sigma = np.asarray(self.sigma, dtype=float)
        self.state = np.zeros_like(self.sigma)
        if self.active:
            self.state = self.sigma * self.rng.standard_normal(self.sigma.shape)

    @property
    def active(self) -> bool:
        return bool(np.any(self.sigma > 0))

    def advance(self, dt_s: float) -> np.ndarray:
        """Step the process by ``dt_s`` [s]; returns the new state."""
        if not self.active or dt_s <= 0:
            return self.state
        decay = math.exp(-dt_s / self.tau_s)
        kick = self.sigma * math.sqrt(1.0 - decay * decay)
        self.state = self.state * decay + kick * self.rng.standard_normal(self.sigma.shape)
        return self.state


@dataclass
class Localisation:
    """The pose-estimate error ``(ex [m], ey [m], eyaw [rad])`` as a function of time."""

    params: RealisticParams
    rng: np.random.Generator
    drift: OUProcess = field(init=False)
    error: np.ndarray = field(init=False)
    next_update_s: float = 0.0

    def __post_init__(self) -> None:
        p = self.params
        sigma = np.array([p.localisation_drift_m, p.localisation_drift_m, p.localisation_drift_rad])
        self.drift = OUProcess(sigma, p.localisation_drift_tau_s, self.rng)
        self.error = np.zeros(3)
        self._refresh()

    @property
    def period_s(self) -> float:
        return 1.0 / self.params.localisation_rate_hz

    def _jitter(self) -> np.ndarray:
        p = self.params
        sigma = np.array(
            [p.localisation_jitter_m, p.localisation_jitter_m, p.localisation_jitter_rad]
        )
        if not np.any(sigma > 0):
            return np.zeros(3)
        return sigma * self.rng.standard_normal(3)

    def _refresh(self) -> None:
        self.error = self.drift.state + self._jitter()

    def at(self, t_s: float) -> np.ndarray:
        """The error in force at simulated time ``t_s`` (updates are catch-up, in order)."""
        while t_s + 1e-9 >= self.next_update_s + self.period_s:
            self.next_update_s += self.period_s
            self.drift.advance(self.period_s)
            self._refresh()
        return self.error


@dataclass
class Perception:
    """The estimated-state layer: what the robot believes, from noisy sensors.

    Attributes:
        params: The realistic tier's parameters.
        generators: One generator per source (:func:`noise_generators`); ``command`` is
            used by the base, the rest here.
        load_attempts: Load attempts drawn so far in the episode.
        pulls: Pulls drawn so far.
    """

    params: RealisticParams
    generators: dict[str, np.random.Generator]
    localisation: Localisation = field(init=False)
    load_attempts: int = 0
    pulls: int = 0
    max_error_m: float = 0.0
    error_sum_m: float = 0.0
    error_samples: int = 0

    def __post_init__(self) -> None:
        self.localisation = Localisation(self.params, self.generators["localisation"])

    # ------------------------------------------------------------------ pose

    def pose(self, world: World) -> tuple[float, float, float]:
        """The robot's estimated pose ``(x [m], y [m], yaw [rad])`` now."""
        assert world.robot is not None
        x, y, yaw = world.robot.pose()
        ex, ey, eyaw = self.localisation.at(world.time_s)
        return (x + ex, y + ey, wrap_angle(yaw + eyaw))

    def record_error(self, world: World) -> float:
        """Measure (for the record only) the estimate's position error now [m]."""
        ex, ey, _ = self.localisation.at(world.time_s)
        err = math.hypot(ex, ey)
        self.max_error_m = max(self.max_error_m, err)
        self.error_sum_m += err
        self.error_samples += 1
        return err

    # ------------------------------------------------------------------ sensing

    def scan(self, world: World, sensing: SensingParams) -> LidarScan:
        """A lidar scan as the robot interprets it: noisy ranges, in its estimated frame.

        The rays leave from the true pose (the sensor is on the robot); the robot puts
        their origin at its estimated position and turns their angles by its heading
        error, so every hit point moves rigidly with the localisation error.
        """
        assert world.robot is not None
        true = world.robot.pose()
        raw = scan(world, true, sensing)
        ranges = raw.ranges_m
        std = self.params.lidar_range_std_m
        if std > 0:
            noise = std * self.generators["lidar"].standard_normal(ranges.shape)
            ranges = np.clip(ranges + noise, 0.0, raw.max_range_m)
        est = self.pose(world)
        dyaw = wrap_angle(est[2] - true[2])
        return LidarScan(
            (est[0], est[1]), raw.angles_rad + dyaw, ranges, raw.hit_body, raw.max_range_m
        )

    def box_estimate(self, world: World, name: str, frames: int = 1) -> tuple[float, float, float]:
        """The box's pose as the robot estimates it ``(x [m], y [m], yaw [rad])``.

        ``frames`` > 1 averages that many independent measurements (camera frames taken
        while the robot stands or turns before a grasp): the box noise shrinks by
        ``sqrt(frames)``, the localisation error does not.
        """
        if frames > 1:
            est = np.array([self.box_estimate(world, name) for _ in range(frames)])
            yaw = math.atan2(np.sin(est[:, 2]).mean(), np.cos(est[:, 2]).mean())
            return (float(est[:, 0].mean()), float(est[:, 1].mean()), yaw)
        assert world.robot is not None
        rx, ry, ryaw = world.robot.pose()
        bx, by, byaw = world.box_pose(name)
        ex, ey, eyaw = self.pose(world)
        # Relative to the true robot, then placed in the estimated frame.
        c, s = math.cos(ryaw), math.sin(ryaw)
        lx, ly = c * (bx - rx) + s * (by - ry), -s * (bx - rx) + c * (by - ry)
        c2, s2 = math.cos(eyaw), math.sin(eyaw)
        x = ex + c2 * lx - s2 * ly
        y = ey + s2 * lx + c2 * ly
        yaw = byaw - ryaw + eyaw
        p = self.params
        rng = self.generators["box"]
        if p.box_pose_std_m > 0:
            dx, dy = p.box_pose_std_m * rng.standard_normal(2)
            x, y = x + float(dx), y + float(dy)
        if p.box_yaw_std_rad > 0:
            yaw += float(p.box_yaw_std_rad * rng.standard_normal())
        return (x, y, wrap_angle(yaw))

    # ------------------------------------------------------------------ actions

    def load_fails(self) -> bool:
        """Draw whether the next load attempt fails (beyond any geometric miss)."""
        self.load_attempts += 1
        if self.load_attempts <= self.params.forced_load_failures:
            return True
        p = self.params.load_failure_prob
        return p > 0 and bool(self.generators["load"].random() < p)

    def slip_share(self) -> float | None:
        """Draw whether the next pull slips, and at which share of its length (0-1)."""
        self.pulls += 1
        if self.pulls <= self.params.forced_slips:
            return 0.5
        p = self.params.slip_prob
        rng = self.generators["slip"]
        if p > 0 and rng.random() < p:
            return float(rng.uniform(0.2, 0.8))
        return None

    def slip_offset(self) -> tuple[float, float, float]:
        """Where a slipped box lands relative to where it let go, in the robot's frame:
        ``(forward [m], sideways [m], turn [rad])``."""
        s = self.params.slip_scatter_m
        if s <= 0:
            return (0.0, 0.0, 0.0)
        dx, dy = s * self.generators["slip"].standard_normal(2)
        dyaw = 0.3 * self.generators["slip"].standard_normal()
        return (float(dx), float(dy), float(dyaw))

    def summary(self) -> dict[str, float]:
        """Localisation error statistics for the record [m]."""
        n = max(self.error_samples, 1)
        return {
            "localisation_error_mean_m": self.error_sum_m / n,
            "localisation_error_max_m": self.max_error_m,
        }
