"""Benchmark rows of the realistic tier: the simple tier's row plus what only this tier measures.

For realistic episodes :class:`~namo_cli.bench.EpisodeWorker` adds
:func:`realistic_columns`: collision and recovery counts as columns, and the whole
``record.realistic`` (every contact event, every replan) as JSON text.
:func:`failure_notes` turns the rows into the explanation of every failure and the
recovery counts that ``table3.md`` carries under the table.
"""

from __future__ import annotations

import json
import math
from typing import Any

import pandas as pd

from namo_cli.bench import _json_safe

#: Columns :func:`realistic_columns` adds (NaN in simple-tier rows).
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


def realistic_columns(record: dict[str, Any]) -> dict[str, Any]:
    """The realistic tier's scalar results and its JSON part, from an episode record."""
    real = record.get("realistic") or {}
    row: dict[str, Any] = {}
    for key in REALISTIC_COLUMNS:
        value = real.get(key, math.nan)
        row[key] = float(value) if isinstance(value, (int, float)) else math.nan
    row["realistic_json"] = json.dumps(_json_safe(real))
    return row


def failure_notes(frame: pd.DataFrame) -> str:
    """Markdown under Table III: every failed episode with its reason, and recovery counts."""
    lines = ["", "## Failures", ""]
    failed = frame[~frame["success"].astype(bool)]
    if failed.empty:
        lines.append("None: every episode reached its goal.")
    else:
        lines.append("| env | strategy | seed | reason | decisions | sim time (s) |")
        lines.append("| --- | --- | ---: | --- | --- | ---: |")
        for _, r in failed.sort_values(["scene", "strategy", "seed"]).iterrows():
            lines.append(
                f"| {r['scene']} | {r['strategy']} | {int(r['seed'])} | {r['failure_reason']} "
                f"| {r['actions'] or '-'} | {float(r['execution_s']):.1f} |"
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
