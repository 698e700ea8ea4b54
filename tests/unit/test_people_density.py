"""The measured pedestrian density and the decision's expected-delay term."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from namo_cli.people.density import (
    DensityEstimate,
    expected_delay_s,
    people_in_scan,
    scan_area_m2,
)
from namo_cli.sim.lidar import PERSON_HIT, LidarScan, ray_angles
from namo_cli.strategies import people_parts


def _scan(hits: list[int], radius_m: float = 2.0) -> LidarScan:
    n = len(hits)
    return LidarScan((0.0, 0.0), ray_angles(n), np.full(n, radius_m), np.array(hits), 5.0)


def test_people_are_runs_of_person_rays_counted_round_the_circle() -> None:
    p = PERSON_HIT
    assert people_in_scan(_scan([-1] * 8)) == 0
    assert people_in_scan(_scan([p, p, -1, 3, p, -1, -1, -1])) == 2
    # a run across the seam (last ray, first ray) is one person
    assert people_in_scan(_scan([p, -1, -1, p, -1, -1, p, p])) == 2
    assert people_in_scan(_scan([p] * 8)) == 1


def test_scan_area_is_the_polygon_of_the_ray_ends() -> None:
    n, r = 720, 2.0
    area = scan_area_m2(_scan([-1] * n, r))
    assert area == pytest.approx(math.pi * r * r, rel=1e-3)


def test_density_is_people_seen_over_area_seen() -> None:
    est = DensityEstimate()
    assert est.per_m2 == 0.0
    est.update(_scan([PERSON_HIT, -1, -1, -1] * 90, 1.0))  # 90 runs of one ray
    est.update(_scan([-1] * 360, 1.0))
    assert est.scans == 2
    assert est.per_m2 == pytest.approx(90 / (2 * math.pi), rel=1e-3)


def test_the_delay_term_is_added_to_both_options_by_distance_driven() -> None:
    def delay(length_m: float) -> float:
        return expected_delay_s(length_m, 0.2, 2.0)  # 2 x 0.2 = 0.4 s per metre

    assert delay(10.0) == pytest.approx(4.0) and delay(math.inf) == math.inf
    parts = {"detour_length_m": 10.0, "rest_length_m": 3.0}
    plan = SimpleNamespace(nav_xy=[[0.0, 0.0], [1.0, 0.0]], pull=SimpleNamespace(length_m=2.0))
    detection = SimpleNamespace(box=SimpleNamespace(pose=(0, 0, 0)), robot_xy_m=(0, 0))
    stock = SimpleNamespace(x_m=0.0, y_m=0.0)
    bypass, removal = people_parts(parts, delay, 20.0, 15.0, detection, stock, plan)
    assert bypass == pytest.approx(24.0)
    assert removal == pytest.approx(15.0 + 0.4 * (1.0 + 2.0 + 3.0))
    assert parts["removal_travel_m"] == pytest.approx(3.0)
    # no detour: bypass stays infinite
    parts = {"detour_length_m": math.inf, "rest_length_m": 3.0}
    bypass, _ = people_parts(parts, delay, math.inf, 15.0, detection, stock, plan)
    assert bypass == math.inf
