"""Tables II and III from benchmark episodes, beside the paper's numbers.

Per environment and strategy: total and planning time as mean +- std over the
successful episodes [s], success rate, regret (total / the oracle's total on the same
draw, averaged over draws where both succeeded), and, for ``ours``, how often its
decisions matched the oracle's. The paper's values come from the packaged copy of
``paper/tables.yaml``.
"""

from __future__ import annotations

import math
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np
import pandas as pd
import yaml

STRATEGY_LABELS = {
    "bypass": "Priority bypass",
    "removal": "Priority removal",
    "detour_first": "Detour first (namosim's agent, beyond the paper)",
    "ours": "Our method",
    "oracle": "Oracle (beyond the paper)",
}


@lru_cache(maxsize=1)
def paper_tables() -> dict[str, Any]:
    """The paper's reported numbers (packaged copy of paper/tables.yaml)."""
    text = (resources.files("namo_cli") / "paper_tables.yaml").read_text(encoding="utf-8")
    return yaml.safe_load(text)


def summarise(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per (tier, scene, strategy): means, stds, success, regret, agreement."""
    rows = []
    oracle = episodes[episodes["strategy"] == "oracle"].set_index(["tier", "scene", "seed"])
    order = {name: k for k, name in enumerate(STRATEGY_LABELS)}
    episodes = episodes.assign(_order=episodes["strategy"].map(order).fillna(len(order)))
    episodes = episodes.sort_values(["tier", "scene", "_order", "seed"], kind="stable")
    for (tier, scene, strategy), group in episodes.groupby(
        ["tier", "scene", "strategy"], sort=False
    ):
        ok = group[group["success"]]
        row: dict[str, Any] = {
            "tier": tier,
            "scene": scene,
            "strategy": strategy,
            "n": len(group),
            "success_rate": float(group["success"].mean()),
            "total_mean_s": float(ok["total_s"].mean()) if len(ok) else math.nan,
            "total_std_s": float(ok["total_s"].std(ddof=0)) if len(ok) else math.nan,
            "planning_mean_s": float(ok["planning_s"].mean()) if len(ok) else math.nan,
            "planning_std_s": float(ok["planning_s"].std(ddof=0)) if len(ok) else math.nan,
            "planning_share": float((ok["planning_s"] / ok["total_s"]).mean())
            if len(ok)
            else math.nan,
            "regret": math.nan,
            "oracle_agreement": math.nan,
        }
        if len(oracle):
            idx = pd.MultiIndex.from_arrays([group["tier"], group["scene"], group["seed"]])
            matched = oracle.reindex(idx)
            both = group["success"].to_numpy() & matched["success"].fillna(False).to_numpy(bool)
            if both.any():
                ratio = group["total_s"].to_numpy()[both] / matched["total_s"].to_numpy()[both]
                row["regret"] = float(np.mean(ratio))
            if strategy != "oracle":
                same = group["actions"].to_numpy() == matched["actions"].fillna("").to_numpy()
                row["oracle_agreement"] = float(np.mean(same))
        rows.append(row)
    return pd.DataFrame(rows)


def _pm(mean: float, std: float, digits: int = 1) -> str:
    if math.isnan(mean):
        return "-"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def _paper_cell(table: str, strategy: str, scene: str) -> tuple[str, str]:
    entry = paper_tables().get(table, {}).get(strategy, {}).get(scene)
    if entry is None:
        return ("-", "-") if strategy in paper_tables().get(table, {}) else ("n/a", "n/a")
    if table == "table2":
        return _pm(entry[0], entry[1]), _pm(entry[2], entry[3], 2)
    return _pm(entry[0], entry[1]), "n/a"


def table_markdown(summary: pd.DataFrame, tier: str, title: str, paper_table: str) -> str:
    """Markdown table of one tier, the paper's values beside the measured ones."""
    lines = [
        f"# {title}",
        "",
        "Measured: mean ± std over the successful episodes; total = execution (simulated) "
        "+ planning (wall clock). Regret = total / the oracle's total on the same start/goal "
        "draw (1.00 = as fast as the oracle). Agreement = share of episodes whose decisions "
        "equal the oracle's. Paper: the values the paper reports (n/a: not in the paper).",
        "",
        "| env | strategy | n | success | total (s) | planning (s) | planning share | regret "
        "| agreement | paper total (s) | paper planning (s) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    part = summary[summary["tier"] == tier]
    for _, r in part.iterrows():
        paper_total, paper_planning = _paper_cell(paper_table, r["strategy"], r["scene"])
        lines.append(
            "| {env} | {strategy} | {n} | {succ:.0%} | {total} | {plan} | {share} | {regret} "
            "| {agree} | {pt} | {pp} |".format(
                env=r["scene"],
                strategy=STRATEGY_LABELS.get(r["strategy"], r["strategy"]),
                n=int(r["n"]),
                succ=r["success_rate"],
                total=_pm(r["total_mean_s"], r["total_std_s"]),
                plan=_pm(r["planning_mean_s"], r["planning_std_s"], 3),
                share="-" if math.isnan(r["planning_share"]) else f"{r['planning_share']:.2%}",
                regret="-" if math.isnan(r["regret"]) else f"{r['regret']:.3f}",
                agree="-" if math.isnan(r["oracle_agreement"]) else f"{r['oracle_agreement']:.0%}",
                pt=paper_total,
                pp=paper_planning,
            )
        )
    return "\n".join(lines) + "\n"


def failure_counts(frame: pd.DataFrame) -> str:
    """Markdown: failed episodes per environment and strategy, grouped by the closed set of
    failure reasons (:class:`namo_cli.failures.Failure`)."""
    failed = frame[~frame["success"].astype(bool)]
    lines = ["", "## Failures by reason", ""]
    if failed.empty:
        return "\n".join([*lines, "None: every episode reached its goal.", ""])
    lines += ["| env | strategy | reason | episodes |", "| --- | --- | --- | ---: |"]
    counts = failed.groupby(["scene", "strategy", "failure_reason"]).size()
    for (scene, strategy, reason), count in counts.items():
        lines.append(f"| {scene} | {strategy} | {reason} | {int(count)} |")
    return "\n".join(lines) + "\n"


def failure_notes(frame: pd.DataFrame) -> str:
    """Markdown under Table III: every failed episode with its reason, and recovery counts."""
    lines = ["", "## Failures", ""]
    failed = frame[~frame["success"].astype(bool)]
    if failed.empty:
        lines.append("None: every episode reached its goal.")
    else:
        lines.append("| env | strategy | seed | reason | detail | decisions | sim time (s) |")
        lines.append("| --- | --- | ---: | --- | --- | --- | ---: |")
        for _, r in failed.sort_values(["scene", "strategy", "seed"]).iterrows():
            lines.append(
                f"| {r['scene']} | {r['strategy']} | {int(r['seed'])} | {r['failure_reason']} "
                f"| {r.get('failure_detail', '') or '-'} | {r['actions'] or '-'} "
                f"| {float(r['execution_s']):.1f} |"
            )
    lines += [
        "",
        "## Recovery (beyond the paper)",
        "",
        "Per environment and strategy, summed over its episodes: robot contacts with walls "
        "or boxes (contact onsets), load attempts and failed loads (missed or failed, then "
        "retried), boxes that slipped in transit (re-detected and decided again), re-plans "
        "after getting stuck; and the mean and largest localisation error [m].",
        "",
        "| env | strategy | episodes | collisions | loads | failed loads | slips | re-plans "
        "| loc. error mean / max (m) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for (scene, strategy), g in frame.groupby(["scene", "strategy"], sort=True):
        lines.append(
            f"| {scene} | {strategy} | {len(g)} | {int(g['n_collisions'].sum())} "
            f"| {int(g['load_attempts'].sum())} | {int(g['load_failures'].sum())} "
            f"| {int(g['slips'].sum())} | {int(g['n_replans'].sum())} "
            f"| {g['localisation_error_mean_m'].mean():.3f} / "
            f"{g['localisation_error_max_m'].max():.3f} |"
        )
    return "\n".join(lines) + "\n"
