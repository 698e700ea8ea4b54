"""How crowded it is, as the robot measures it, and what that costs a path: the expected
delay term of the bypass-or-remove decision among people.

Measured density. Every lidar scan shows some people (rays that end on a person:
``hit_body == PERSON_HIT``; consecutive such rays are one person) over the area the scan
covers (the polygon of its ray end points). :class:`DensityEstimate` accumulates both
over the episode, ``rho = sum(people seen) / sum(area seen)`` [people / m^2]: a robot
learns how busy the building is as it drives, and the decision uses what it has seen so
far, never the simulation's setting.

Expected delay (a documented model, not a learned one). People cost a robot time in
proportion to the distance it drives among them and to how many there are:

    delay_s(L) = k * rho * L

with ``k`` [s m] (``people.delay_k_s_m``) calibrated on a layout family that is not an
evaluation scene: 40 ``borderline`` layouts, one draw each, priority bypass at light and
busy (``namo people --envs borderline_0,... --strategies bypass``), the extra execution
time with people over the same draw without them against ``rho * L``, least squares
through the origin: k = 6.5 s m (MAE 7.5 s; mean bias +1.9 s at busy, -1.6 s at light;
the realised delays are skewed: median 2.0 s and 11.7 s, mean 6.9 s and 16.8 s). An
earlier people model, which routed through boxes and pressed against them, fitted
``rho**2`` better (k = 23 s m^3); with box-aware routing and yielding the square fits
worse (light biased by -5.2 s) and the first power is used. The model is applied to every
metre an option drives: the detour for bypass; the approach, the pull and the rest of the
way for removal. Table V checks it against the realised delays on the evaluation scenes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from namo_cli.sim.lidar import PERSON_HIT, LidarScan


def people_in_scan(scan: LidarScan) -> int:
    """People a scan sees: runs of consecutive rays (cyclic) that end on a person."""
    on = scan.hit_body == PERSON_HIT
    if not on.any():
        return 0
    if on.all():
        return 1
    starts = on & ~np.roll(on, 1)
    return int(starts.sum())


def scan_area_m2(scan: LidarScan) -> float:
    """Area [m^2] of the polygon of the scan's ray end points (what it covers)."""
    pts = scan.endpoints()
    x, y = pts[:, 0], pts[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@dataclass
class DensityEstimate:
    """People per m^2 as seen so far (see the module docstring).

    Attributes:
        people_seen: Sum over scans of the people each saw.
        area_seen_m2: Sum over scans of the area each covered [m^2].
        scans: Scans counted.
    """

    people_seen: float = 0.0
    area_seen_m2: float = 0.0
    scans: int = 0

    def update(self, scan: LidarScan) -> None:
        """Count one scan."""
        self.people_seen += people_in_scan(scan)
        self.area_seen_m2 += scan_area_m2(scan)
        self.scans += 1

    @property
    def per_m2(self) -> float:
        """Measured density [people / m^2]; 0 before any scan."""
        return self.people_seen / self.area_seen_m2 if self.area_seen_m2 > 0 else 0.0


def expected_delay_s(length_m: float, density_per_m2: float, k_s_m: float) -> float:
    """``k * rho * L`` [s]: the expected extra time of driving ``length_m`` [m] among
    ``density_per_m2`` people per m^2 (``inf`` length gives ``inf``)."""
    if math.isinf(length_m):
        return math.inf
    return k_s_m * density_per_m2 * max(length_m, 0.0)
