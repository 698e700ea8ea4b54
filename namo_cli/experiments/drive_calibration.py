"""How much slower the realistic drive is than its noise-free rollout.

The realistic tier's traverse estimate (the bypass and rest-of-the-way terms of eq. 4-5)
is the drive's own control law rolled out without noise
(:func:`~namo_cli.sim.carrot.rollout_time_s`). With the tier's noise on (localisation
drift and jitter, command noise) the same drive corrects, slows and turns more: this
module measures by how much, on development layouts with their boxes taken out, so that
nothing but the drive is timed: one start/goal draw per task, driven by the platform as
in an episode (``bypass`` strategy, nothing to bypass), against the rollout of the path
it was given. ``realistic.traverse_slowdown`` takes the measured mean.

The layouts are family draws (:mod:`namo_cli.scenes.families`) with a seed other than
the benchmark's, so the calibration never sees an evaluation layout.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pandas as pd

from namo_cli.artifacts import params_digest
from namo_cli.params import Params

#: Columns of one calibration drive.
DRIVE_COLUMNS = (
    "scene",
    "family",
    "seed",
    "success",
    "n_replans",
    "path_length_m",
    "realised_s",
    "rollout_s",
    "ratio",
    "params_hash",
)


def calibration_tasks(params: Params) -> list[tuple[str, str, int]]:
    """``(scene name, family, seed)`` of every drive, in a fixed order."""
    cfg = params.calibrate_drive
    return [
        (f"{family}_s{cfg.scene_seed}_{i:03d}", family, seed)
        for family in cfg.families
        for i in range(cfg.n)
        for seed in range(cfg.seeds)
    ]


def drive_params_hash(params: Params) -> str:
    """What a drive's result depends on (the slowdown itself excluded: it only scales
    the estimate, never the drive)."""
    data = params.to_dict()
    realistic = dict(data["realistic"])
    realistic.pop("traverse_slowdown", None)
    key = {k: data[k] for k in ("seed", "grid", "robot", "sensing", "sim")}
    key["realistic"] = realistic
    key["scene_seed"] = params.calibrate_drive.scene_seed
    return params_digest(key)


class DriveRunner:
    """Drives calibration tasks in one process (a worker's state)."""

    def __init__(self, params: Params, proposer: Any) -> None:
        from namo_cli.platforms.tiers import tier_spec
        from namo_cli.strategies import BypassStrategy

        self.params = params
        self.proposer = proposer
        self.strategy = BypassStrategy()
        self.hash = drive_params_hash(params)
        # The realistic base's limits, which the episode's platform drives with.
        self.base = tier_spec("realistic").effective_params(params)

    def run(self, task: tuple[str, str, int]) -> dict[str, Any]:
        """Drive one task; its row (:data:`DRIVE_COLUMNS`)."""
        from namo_cli.episode import run_episode
        from namo_cli.scenes.registry import resolve_scene
        from namo_cli.sim.carrot import rollout_time_s

        name, family, seed = task
        scene = dataclasses.replace(resolve_scene(name), boxes=())
        record = run_episode(
            scene, self.strategy, seed, self.params, self.proposer, tier="realistic"
        )
        path = np.asarray(record.initial_path_xy_m, dtype=float).reshape(-1, 2)
        rollout = math.nan
        if len(path) > 1:
            # The episode starts the base at yaw 0 where the path begins.
            rollout = rollout_time_s(
                path,
                0.0,
                self.base.realistic,
                self.base.sim,
                start_xy_m=tuple(record.start_xy_m),
            )
        realised = float(record.execution_s)
        return {
            "scene": name,
            "family": family,
            "seed": seed,
            "success": bool(record.success),
            "n_replans": int(record.extra.get("n_replans", 0)),
            "path_length_m": float(record.initial_path_m),
            "realised_s": realised,
            "rollout_s": rollout,
            "ratio": realised / rollout if rollout > 0 else math.nan,
            "params_hash": self.hash,
        }


def clean_drives(frame: pd.DataFrame) -> pd.DataFrame:
    """The drives that measure the drive: arrived, with no re-plan, of a real path."""
    ok = frame["success"] & (frame["n_replans"] == 0) & np.isfinite(frame["ratio"])
    return frame[ok]


def calibration_summary(frame: pd.DataFrame) -> dict[str, Any]:
    """Mean, median and spread of realised / rollout over the clean drives, overall and
    per family; ``slowdown`` is the mean ratio minus 1 (what the parameter takes)."""
    clean = clean_drives(frame)
    if clean.empty:
        return {"drives": int(len(frame)), "clean": 0}
    ratio = clean["ratio"].to_numpy()
    sem = float(ratio.std(ddof=1) / math.sqrt(len(ratio))) if len(ratio) > 1 else math.nan
    return {
        "drives": int(len(frame)),
        "clean": int(len(clean)),
        "slowdown": float(ratio.mean() - 1.0),
        "slowdown_ci95": [
            float(ratio.mean() - 1 - 1.96 * sem),
            float(ratio.mean() - 1 + 1.96 * sem),
        ],
        "median_ratio": float(np.median(ratio)),
        "ratio_q05_q95": [float(np.quantile(ratio, 0.05)), float(np.quantile(ratio, 0.95))],
        "mean_error_rollout_s": float((clean["realised_s"] - clean["rollout_s"]).mean()),
        "per_family": {
            fam: {"clean": int(len(g)), "slowdown": float(g["ratio"].mean() - 1.0)}
            for fam, g in clean.groupby("family", sort=True)
        },
    }


def calibration_markdown(summary: dict[str, Any], current: float) -> str:
    """The calibration as a short report, against the slowdown ``params.yaml`` has."""
    if not summary.get("clean"):
        return "# Drive calibration\n\nNo clean drive (arrived, no re-plan): nothing measured.\n"
    lo, hi = summary["slowdown_ci95"]
    q05, q95 = summary["ratio_q05_q95"]
    lines = [
        "# Drive calibration: the realistic drive against its noise-free rollout",
        "",
        f"{summary['clean']} clean drives of {summary['drives']} (arrived, no re-plan), "
        "development layouts with their boxes taken out; realised time (simulated) over "
        "the rollout of the same path.",
        "",
        f"* measured slowdown (mean ratio - 1): **{summary['slowdown']:.3f}** "
        f"(95 % CI {lo:.3f} to {hi:.3f}); median ratio {summary['median_ratio']:.3f}, "
        f"5-95 % {q05:.3f} to {q95:.3f}",
        f"* `realistic.traverse_slowdown` in use: {current:.3f}",
        "",
        "| family | clean drives | slowdown |",
        "| --- | ---: | ---: |",
    ]
    for fam, row in summary["per_family"].items():
        lines.append(f"| {fam} | {row['clean']} | {row['slowdown']:.3f} |")
    return "\n".join(lines) + "\n"
