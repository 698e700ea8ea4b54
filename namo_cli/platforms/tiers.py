"""The tier registry: a tier is a platform plus what the pipeline says about it.

Every place that depends on the tier (the episode, the benchmark's defaults and table,
the removal-time samples, artifact file names) looks its :class:`TierSpec` up here by
name; nothing else compares tier names. A new tier is one entry in :data:`TIERS`, and
the platform contract test (``tests/contract/test_platforms.py``) runs on it at once.

Platform modules import pybullet, so the registry imports them only when a platform
is built: ``namo --help`` and the pipeline's bookkeeping stay fast.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING, Any

from namo_cli.errors import NamoInputError
from namo_cli.params import BenchmarkParams, Params, RobotParams

if TYPE_CHECKING:
    from namo_cli.platforms.base import Platform

#: Columns a realistic-tier benchmark row adds (what only that platform measures).
REALISTIC_COLUMNS: tuple[str, ...] = (
    "n_collisions",
    "n_carried_contacts",
    "contact_s",
    "load_attempts",
    "load_failures",
    "slips",
    "n_replans",
    "localisation_error_mean_m",
    "localisation_error_max_m",
    "goal_error_m",
)


def _simple_params(params: Params) -> Params:
    return params


def realistic_params(params: Params) -> Params:
    """``params`` with the robot section replaced by the realistic base's geometry and limits.

    Everything downstream (the belief's inflation, the strategies' speed, the pull
    planner's disc) then plans for the Jackal-sized base.
    """
    r = params.realistic
    robot = RobotParams(
        radius_m=r.radius_m,
        speed_mps=r.speed_mps,
        accel_mps2=r.accel_mps2,
        yaw_rate_radps=r.yaw_rate_radps,
    )
    return dataclasses.replace(params, robot=robot)


@dataclass(frozen=True)
class TierSpec:
    """One tier.

    Attributes:
        name: As on the command line (``--tier``).
        file_suffix: Appended to the tier's artifact file names and stage ids (the
            paper's first tier has none, so its files keep the names of the design card).
        table_id: The paper's table (``table2``, ``table3``) in ``paper_tables.yaml``.
        table_title: The table's heading.
        failure_notes: The table lists every failed episode and the recovery counts.
        extra_columns: Scalar columns of the platform's extra metrics in a benchmark row.
        effective_params: The parameters the platform runs with (its robot section).
        start_clearance: Clearance of a start/goal draw from walls and boxes [m], from
            the effective parameters.
        benchmark_defaults: ``(n, envs)`` of the benchmark when not given.
        load_platform: Imports the platform module: its ``PLATFORM`` class (with
            ``build(scene, params, start, seed, gui)``) and ``removal_in_fresh_world``.
    """

    name: str
    file_suffix: str
    table_id: str
    table_title: str
    failure_notes: bool
    extra_columns: tuple[str, ...]
    effective_params: Callable[[Params], Params]
    start_clearance: Callable[[Params], float]
    benchmark_defaults: Callable[[BenchmarkParams], tuple[int, tuple[str, ...]]]
    load_platform: Callable[[], ModuleType]

    @property
    def table_file(self) -> str:
        """The table's file name under ``artifacts/benchmark/``."""
        return f"{self.table_id}.md"

    def stage_id(self, command: str) -> str:
        """The pipeline id of ``command`` at this tier (``benchmark-realistic``)."""
        return command + self.file_suffix.replace("_", "-")

    def build(
        self, scene: Any, params: Params, start_xy_m: tuple[float, float], seed: int, gui: bool
    ) -> Platform:
        """The platform of one episode (a context manager that closes its world)."""
        return self.load_platform().PLATFORM.build(scene, params, start_xy_m, seed, gui)

    def removal_in_fresh_world(self, *args: Any, **kwargs: Any) -> Any:
        """One removal from scratch on this tier's platform (a removal-time sample); see
        :func:`namo_cli.platforms.simple.removal_in_fresh_world`."""
        return self.load_platform().removal_in_fresh_world(*args, **kwargs)


def _load_simple() -> ModuleType:
    from namo_cli.platforms import simple

    return simple


def _load_realistic() -> ModuleType:
    from namo_cli.platforms import realistic

    return realistic


def _simple_clearance(params: Params) -> float:
    from namo_cli.belief import Belief

    return params.robot.radius_m + Belief.margin_m


TIERS: dict[str, TierSpec] = {
    "simple": TierSpec(
        name="simple",
        file_suffix="",
        table_id="table2",
        table_title="Table II: average timings, pybullet tier",
        failure_notes=False,
        extra_columns=(),
        effective_params=_simple_params,
        start_clearance=_simple_clearance,
        benchmark_defaults=lambda b: (b.n, b.envs),
        load_platform=_load_simple,
    ),
    "realistic": TierSpec(
        name="realistic",
        file_suffix="_realistic",
        table_id="table3",
        table_title="Table III: average total time, realistic tier",
        failure_notes=True,
        extra_columns=REALISTIC_COLUMNS,
        effective_params=realistic_params,
        # The decisions' clearance: the goal must be reachable for a detour planned with it.
        start_clearance=lambda p: (
            p.robot.radius_m + p.realistic.planning_margin_m + p.realistic.decision_margin_m
        ),
        benchmark_defaults=lambda b: (b.n_realistic, b.envs_realistic),
        load_platform=_load_realistic,
    ),
}


def tier_spec(name: str) -> TierSpec:
    """The registered tier called ``name``.

    Raises:
        NamoInputError: Unknown tier (the message lists the known ones).
    """
    try:
        return TIERS[name]
    except KeyError:
        raise NamoInputError(f"unknown tier '{name}' (known: {', '.join(TIERS)})") from None
