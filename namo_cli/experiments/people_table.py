"""Table V (beyond the paper): the strategies among pedestrians, and what the stock pose
costs the people who walk past it afterwards.

Rows: scene x people level (none, light, busy) x strategy x social cost (w/, w/o). Per
row: episodes, success, the robot's total time (simulated execution + wall-clock
planning, over successes), robot-person contacts (all episodes), the time the robot was
held back for people (simulated), and, from the stock-pose delay study
(:mod:`namo_cli.people.stock_delay`), the mean delay per person [s] that the box's final
pose imposes on a crowd walking past it afterwards, against the same crowd (same seeds)
with the box taken away, and against the box left where it stood.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from namo_cli.artifacts import atomic_path

#: The row key of Table V.
KEY = ["scene", "level", "strategy", "social"]


def _fmt(mean: float, sd: float | None = None, digits: int = 1) -> str:
    if not math.isfinite(mean):
        return "-"
    if sd is None or not math.isfinite(sd):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {sd:.{digits}f}"


def table5_frame(episodes: pd.DataFrame, delays: pd.DataFrame) -> pd.DataFrame:
    """One row per :data:`KEY`: success, total time, contacts, held time, stock delay.

    Args:
        episodes: Benchmark rows with ``level`` and ``social`` columns (and the people
            columns where people walked).
        delays: :func:`~namo_cli.people.stock_delay.episode_stock_delays` rows with
            ``level`` and ``social``, one per moved box.
    """
    rows = []
    for key, g in episodes.groupby(KEY, sort=False):
        ok = g[g["success"]]
        contacts = g["people_contacts"] if "people_contacts" in g else pd.Series(dtype=float)
        held = g["people_held_s"] if "people_held_s" in g else pd.Series(dtype=float)
        row = dict(zip(KEY, key, strict=True))
        row.update(
            n=len(g),
            success=float(g["success"].mean()),
            total_s=float(ok["total_s"].mean()) if len(ok) else math.nan,
            total_sd_s=float(ok["total_s"].std()) if len(ok) > 1 else math.nan,
            contacts=int(contacts.fillna(0).sum()),
            held_s=float(held.mean()) if len(held.dropna()) else 0.0,
        )
        d = delays
        if len(d):
            d = d[(d["scene"] == key[0]) & (d["level"] == key[1]) & (d["strategy"] == key[2])]
            d = d[(d["social"] == key[3]) & (d["skipped"] == "")]
        row["moved_boxes"] = len(d)
        for col in ("delay_vs_no_box_s", "delay_vs_origin_s"):
            values = d[col].to_numpy(float) if len(d) else np.array([])
            row[col] = float(values.mean()) if len(values) else math.nan
            row[col.removesuffix("_s") + "_sd_s"] = (
                float(values.std(ddof=1)) if len(values) > 1 else math.nan
            )
        rows.append(row)
    return pd.DataFrame(rows)


def table5_markdown(frame: pd.DataFrame, delay_people: str) -> str:
    """Table V as Markdown, with what each column means."""
    lines = [
        "# Table V (beyond the paper): the strategies among pedestrians",
        "",
        "Total time = simulated execution + wall-clock planning, mean ± sd over successes. "
        "Contacts: robot or carried box touching a person, summed over all episodes. "
        "Held: simulated time the robot waited or slowed for people (mean per episode). "
        f"Stock delay: mean extra delay per person [s] of a {delay_people} crowd walking "
        "past the box's final pose afterwards, against the same crowd (same seeds) with "
        "the box taken away (vs no box) and with the box left where it stood (vs origin; "
        "negative = the stock pose hinders people less than the box did), mean ± sd over "
        "the moved boxes.",
        "",
        "| scene | people | strategy | scost | n | success | total (s) | contacts "
        "| held (s) | moved boxes | stock delay vs no box (s) | vs origin (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in frame.to_dict("records"):
        lines.append(
            f"| {r['scene']} | {r['level']} | {r['strategy']} | {'w' if r['social'] else 'w/o'} "
            f"| {r['n']} | {100 * r['success']:.0f}% | {_fmt(r['total_s'], r['total_sd_s'])} "
            f"| {r['contacts']} | {_fmt(r['held_s'])} | {r['moved_boxes']} "
            f"| {_fmt(r['delay_vs_no_box_s'], r['delay_vs_no_box_sd_s'], 2)} "
            f"| {_fmt(r['delay_vs_origin_s'], r['delay_vs_origin_sd_s'], 2)} |"
        )
    return "\n".join(lines) + "\n"


def social_effect(delays: pd.DataFrame) -> pd.DataFrame:
    """Per strategy: the stock delay (vs no box) with the social cost minus without it,
    paired by (scene, level, seed, box) where both settings moved the box [s]."""
    ok = delays[delays["skipped"] == ""]
    key = ["scene", "level", "strategy", "seed", "box"]
    w = ok[ok["social"]].set_index(key)["delay_vs_no_box_s"]
    wo = ok[~ok["social"].astype(bool)].set_index(key)["delay_vs_no_box_s"]
    both = pd.concat([w.rename("w"), wo.rename("wo")], axis=1, join="inner").reset_index()
    rows = []
    for strategy, g in both.groupby("strategy"):
        diff = (g["w"] - g["wo"]).to_numpy(float)
        rows.append(
            {
                "strategy": strategy,
                "pairs": len(diff),
                "w_scost_s": float(g["w"].mean()),
                "wo_scost_s": float(g["wo"].mean()),
                "difference_s": float(diff.mean()),
                "difference_sd_s": float(diff.std(ddof=1)) if len(diff) > 1 else math.nan,
            }
        )
    return pd.DataFrame(rows)


def plot_stock_delay(delays: pd.DataFrame, path: Path) -> None:
    """Per scene: the delay each stock pose imposes (vs no box), w/ and w/o social cost."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = delays[delays["skipped"] == ""] if len(delays) else delays
    scenes = sorted(ok["scene"].unique()) if len(ok) else []
    fig, ax = plt.subplots(figsize=(max(4.0, 1.2 * len(scenes) + 2), 3.2))
    for k, (social, colour) in enumerate(((True, "tab:green"), (False, "tab:red"))):
        for j, scene in enumerate(scenes):
            v = ok[(ok["scene"] == scene) & (ok["social"] == social)]["delay_vs_no_box_s"]
            x = j + (k - 0.5) * 0.3 + np.linspace(-0.08, 0.08, max(len(v), 1))[: len(v)]
            label = ("w scost" if social else "w/o scost") if j == 0 else None
            ax.scatter(x, v, s=10, color=colour, alpha=0.6, label=label)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xticks(range(len(scenes)), scenes)
    ax.set_xlabel("scene")
    ax.set_ylabel("delay per person vs no box [s]")
    ax.set_title("What the stock pose costs the people who walk past it")
    if scenes:
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)


def delay_pairs(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per episode with people: the realised delay (its execution time minus that of the
    same strategy on the same draw with no one walking, both successful) beside
    ``rho * L`` (the density the robot saw times the distance it drove), the regressor
    of :func:`namo_cli.people.density.expected_delay_s`. Simulated time only."""
    key = ["scene", "strategy", "seed", "social"]
    ok = episodes[episodes["success"]]
    base = ok[ok["level"] == "none"].set_index(key)["execution_s"]
    rows = []
    for r in ok[ok["level"] != "none"].to_dict("records"):
        k = tuple(r[c] for c in key)
        if k not in base.index or "people_seen_per_m2" not in r:
            continue
        rows.append(
            {
                **{c: r[c] for c in key},
                "level": r["level"],
                "realised_delay_s": float(r["execution_s"] - base.loc[k]),
                "rho_l_m": float(r["people_seen_per_m2"] * r["path_length_m"]),
            }
        )
    return pd.DataFrame(rows)


def fit_delay_k(pairs: pd.DataFrame) -> float:
    """Least-squares ``k`` [s m] of ``realised = k * rho * L`` through the origin."""
    x = pairs["rho_l_m"].to_numpy(float)
    y = pairs["realised_delay_s"].to_numpy(float)
    return float((x * y).sum() / (x * x).sum()) if (x * x).sum() > 0 else 0.0


def delay_check_markdown(pairs: pd.DataFrame, k_s_m: float) -> str:
    """The expected-delay model against the realised delays, per level and strategy."""
    if not len(pairs):
        return ""
    lines = [
        "",
        f"## The decision's delay model against the realised delays (k = {k_s_m:g} s m)",
        "",
        "Realised: execution time with people minus the same draw without (simulated). "
        "Predicted: k x density seen x distance driven. MAE and bias in seconds.",
        "",
        "| level | strategy | episodes | realised (s) | predicted (s) | MAE (s) | bias (s) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for (level, strategy), g in pairs.groupby(["level", "strategy"], sort=False):
        pred = k_s_m * g["rho_l_m"].to_numpy(float)
        real = g["realised_delay_s"].to_numpy(float)
        lines.append(
            f"| {level} | {strategy} | {len(g)} | {real.mean():.1f} | {pred.mean():.1f} "
            f"| {np.abs(pred - real).mean():.1f} | {(pred - real).mean():+.1f} |"
        )
    return "\n".join(lines) + "\n"
