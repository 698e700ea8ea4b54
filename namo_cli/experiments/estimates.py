"""How good the decision's two estimates are: predicted against realised time to goal.

At its first detection, ``ours`` predicts the time to the goal by each option (eq. 4-5,
``bypass_time_s`` and ``removal_time_s`` of its decision). The oracle, on the same seeded
draw, meets the same detection at the same simulated time and plays both options to the
end (``oracle_execution_s`` of its decision): the realised time to goal of an option is
that branch's simulated end time minus the detection time. Planning time is left out of
both sides (wall clock: it cannot be compared between runs). Only first decisions are
paired: later ones depend on the branch taken.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from namo_cli.artifacts import atomic_path

#: Columns of :func:`estimate_pairs`.
PAIR_COLUMNS = ("tier", "scene", "seed", "option", "predicted_s", "realised_s")


def _first(decisions_json: str) -> dict[str, Any] | None:
    decisions = json.loads(decisions_json)
    return decisions[0] if decisions else None


def estimate_pairs(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per (draw, option): ``ours``' prediction and the oracle's realised time."""
    rows = []
    key = ["tier", "scene", "seed"]
    ours = episodes[episodes["strategy"] == "ours"].set_index(key)
    oracle = episodes[episodes["strategy"] == "oracle"].set_index(key)
    for idx in ours.index.intersection(oracle.index):
        mine, best = (
            _first(ours.loc[idx, "decisions_json"]),
            _first(oracle.loc[idx, "decisions_json"]),
        )
        if mine is None or best is None or mine["box"] != best["box"]:
            continue
        if abs(float(mine["t_s"]) - float(best["t_s"])) > 1e-6:
            continue  # not the same detection
        realised = best.get("oracle_execution_s") or {}
        for option, column in (("bypass", "bypass_time_s"), ("remove", "removal_time_s")):
            predicted, done = mine.get(column), realised.get(option)
            if not isinstance(predicted, (int, float)) or not isinstance(done, (int, float)):
                continue
            if math.isfinite(predicted) and math.isfinite(done):
                rows.append((*idx, option, float(predicted), float(done) - float(mine["t_s"])))
    return pd.DataFrame(rows, columns=list(PAIR_COLUMNS))


def estimate_errors(pairs: pd.DataFrame) -> pd.DataFrame:
    """Per (tier, scene, option): pairs, mean absolute error [s], and as a share of the
    mean realised time."""
    out = []
    for (tier, scene, option), g in pairs.groupby(["tier", "scene", "option"], sort=True):
        mae = float((g["predicted_s"] - g["realised_s"]).abs().mean())
        out.append(
            {
                "tier": tier,
                "scene": scene,
                "option": option,
                "n": len(g),
                "mae_s": mae,
                "mean_realised_s": float(g["realised_s"].mean()),
                "relative_mae": mae / float(g["realised_s"].mean()),
                "bias_s": float((g["predicted_s"] - g["realised_s"]).mean()),
            }
        )
    return pd.DataFrame(out)


def errors_markdown(errors: pd.DataFrame) -> str:
    """The errors as a markdown table (target: relative MAE <= 10 %)."""
    if errors.empty:
        return "No (ours, oracle) pairs on the same draws: run both strategies.\n"
    lines = [
        "| tier | env | option | pairs | MAE (s) | mean realised (s) | MAE / realised | bias (s) |",
        "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for _, r in errors.iterrows():
        lines.append(
            f"| {r['tier']} | {r['scene']} | {r['option']} | {int(r['n'])} | {r['mae_s']:.2f} "
            f"| {r['mean_realised_s']:.1f} | {r['relative_mae']:.1%} | {r['bias_s']:+.2f} |"
        )
    return "\n".join(lines) + "\n"


def plot_estimates(pairs: pd.DataFrame, path: Path) -> None:
    """Predicted against realised time to goal, one panel per option (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 4.4), dpi=110)
    for ax, option in zip(axes, ("bypass", "remove"), strict=True):
        g = pairs[pairs["option"] == option]
        for tier, t in g.groupby("tier"):
            ax.scatter(t["realised_s"], t["predicted_s"], s=10, label=tier)
        if len(g):
            lo = float(np.nanmin(g[["realised_s", "predicted_s"]].to_numpy()))
            hi = float(np.nanmax(g[["realised_s", "predicted_s"]].to_numpy()))
            ax.plot([lo, hi], [lo, hi], "k--", lw=1)
        ax.set_title(f"{option}: predicted vs realised time to goal")
        ax.set_xlabel("realised (oracle branch, simulated) [s]")
        ax.set_ylabel("predicted by ours [s]")
        ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
