"""Table I: stock-region proposers compared on the same situations (IV-A.2).

Per method: AMD, the average moving distance from the box to the proposed pose [m];
ASC, the average social cost at the proposed pose; APT, the average prediction time
[s] (wall clock of ``propose``, crops included); all three over the proposals found.
Beyond the paper, and needed to read them honestly:

* ``success``: share of the *feasible* situations where the method found a valid pose.
  A situation is feasible for a configuration when an exact breadth-first search over
  its moves reaches a valid pose within N moves (what the policy could at best do);
  ``infeasible_share`` is reported beside it.
* ``found``: share of all situations with a proposal (search may find poses the policy
  cannot reach in N moves).
* ``amd_common_m``, ``asc_common``: AMD and ASC over the situations where every method
  of the block found a pose, so that the methods are compared on the same cases.
* ``invalid``: proposals that break a constraint of III-B (must be 0).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from importlib import resources

import numpy as np
import pandas as pd
import yaml

from namo_cli.stock.proposers import StockProposer
from namo_cli.stock.situations import SituationBank

#: Table I's rows, in the paper's order.
TABLE1_METHODS: tuple[str, ...] = (
    "rl_noscost",
    "search_noscost",
    "rl_scost",
    "search_scost",
    "sampling_scost",
)
#: Printed names of the methods.
METHOD_LABELS: dict[str, str] = {
    "rl_noscost": "RL (w/o scost)",
    "search_noscost": "Search (w/o scost)",
    "rl_scost": "RL (w scost)",
    "search_scost": "Search method (w scost)",
    "sampling_scost": "Sampling (w scost)",
    "sampling_noscost": "Sampling (w/o scost)",
}


def paper_table1() -> dict[str, tuple[float, float, float]]:
    """The paper's Table I: method -> ``(AMD [m], ASC, APT [s])``."""
    text = resources.files("namo_cli").joinpath("paper_tables.yaml").read_text(encoding="utf-8")
    rows = yaml.safe_load(text)["table1"]["rows"]
    return {k: (float(v[0]), float(v[1]), float(v[2])) for k, v in rows.items()}


def run_proposers(
    bank: SituationBank,
    proposers: Mapping[str, StockProposer],
    label: str,
    advance: Callable[[int], None] | None = None,
) -> pd.DataFrame:
    """Every proposer on every situation of ``bank``, timed.

    Args:
        bank: The test situations.
        proposers: Method name -> proposer.
        label: Name of the test set (a column of the result).
        advance: Called with 1 after each situation (a progress bar).

    Returns:
        One row per (method, situation): ``set, method, situation, scene, found, x_m,
        y_m, move_m, social_cost, steps, time_s, valid``.
    """
    rows = []
    for k in range(len(bank)):
        situation = bank.situation(k)
        for method, proposer in proposers.items():
            t0 = time.perf_counter()
            proposal = proposer.propose(situation)
            dt = time.perf_counter() - t0
            row = {
                "set": label,
                "method": method,
                "situation": k,
                "scene": bank.scene_of(k),
                "found": proposal is not None,
                "x_m": np.nan,
                "y_m": np.nan,
                "move_m": np.nan,
                "social_cost": np.nan,
                "steps": 0,
                "time_s": dt,
                "valid": False,
            }
            if proposal is not None:
                cell = situation.spec.world_to_cell(proposal.x_m, proposal.y_m)
                row.update(
                    x_m=proposal.x_m,
                    y_m=proposal.y_m,
                    move_m=proposal.move_m,
                    social_cost=proposal.social_cost,
                    steps=proposal.steps,
                    valid=situation.is_valid(cell),
                )
            rows.append(row)
        if advance is not None:
            advance(1)
    return pd.DataFrame(rows)


def table1(
    records: pd.DataFrame,
    feasible: np.ndarray,
    methods: Mapping[str, str],
    label: str,
    config: str,
) -> pd.DataFrame:
    """Table I's metrics for one test set and one configuration.

    Args:
        records: :func:`run_proposers` rows of this test set.
        feasible: ``(n,) bool`` per situation, for this configuration.
        methods: Table row name -> method name in ``records`` (e.g. ``rl_scost`` ->
            ``improved/rl_scost``).
        label: Test set name.
        config: Configuration name.

    Returns:
        One row per method: ``set, config, method, n, n_feasible, infeasible_share,
        success, found, amd_m, asc, apt_s, amd_common_m, asc_common, invalid``.
    """
    n = int(feasible.size)
    by_method = {
        row: records[records["method"] == m].sort_values("situation") for row, m in methods.items()
    }
    common = np.ones(n, dtype=bool)
    for frame in by_method.values():
        common &= frame["found"].to_numpy()
    out = []
    for row, frame in by_method.items():
        found = frame["found"].to_numpy()
        hit = frame[found]
        both = frame[common]
        out.append(
            {
                "set": label,
                "config": config,
                "method": row,
                "n": n,
                "n_feasible": int(feasible.sum()),
                "infeasible_share": float(1.0 - feasible.mean()) if n else float("nan"),
                "success": float(found[feasible].mean()) if feasible.any() else float("nan"),
                "found": float(found.mean()) if n else float("nan"),
                "amd_m": float(hit["move_m"].mean()) if len(hit) else float("nan"),
                "asc": float(hit["social_cost"].mean()) if len(hit) else float("nan"),
                "apt_s": float(frame["time_s"].mean()) if n else float("nan"),
                "amd_common_m": float(both["move_m"].mean()) if len(both) else float("nan"),
                "asc_common": float(both["social_cost"].mean()) if len(both) else float("nan"),
                "n_common": int(common.sum()),
                "invalid": int((found & ~frame["valid"].to_numpy()).sum()),
            }
        )
    return pd.DataFrame(out)


def fmt(value: float, digits: int = 2) -> str:
    """``value`` with ``digits`` decimals, ``n/a`` when missing or not finite."""
    return "n/a" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def pct(value: float) -> str:
    """A share as a percentage with one decimal, ``n/a`` when missing."""
    return "n/a" if value is None or not np.isfinite(value) else f"{100 * value:.1f} %"


def block_markdown(block: pd.DataFrame, paper: Mapping[str, tuple[float, float, float]]) -> str:
    """One configuration's rows as a markdown table, the paper's values beside."""
    lines = [
        "| method | AMD (m) | ASC | APT (ms) | success (feasible) | found (all) "
        "| AMD common (m) | ASC common | paper AMD | paper ASC | paper APT (ms) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for _, r in block.iterrows():
        amd_p, asc_p, apt_p = paper.get(r["method"], (np.nan, np.nan, np.nan))
        lines.append(
            f"| {METHOD_LABELS.get(r['method'], r['method'])} | {fmt(r['amd_m'])} "
            f"| {fmt(r['asc'])} | {fmt(1e3 * r['apt_s'], 2)} | {pct(r['success'])} "
            f"| {pct(r['found'])} | {fmt(r['amd_common_m'])} | {fmt(r['asc_common'])} "
            f"| {fmt(amd_p)} | {fmt(asc_p)} | {fmt(1e3 * apt_p, 0)} |"
        )
    return "\n".join(lines)


def _row(table: pd.DataFrame, label: str, config: str, method: str) -> pd.Series | None:
    hit = table[(table["set"] == label) & (table["config"] == config) & (table["method"] == method)]
    return None if hit.empty else hit.iloc[0]


def targets(
    table: pd.DataFrame, paper_set: str, heldout_set: str
) -> list[tuple[str, str, bool | None]]:
    """The issue's targets: ``(target, measured, met)`` (``met`` None = not measured)."""
    out: list[tuple[str, str, bool | None]] = []
    for config in sorted(table["config"].unique()):
        r = _row(table, paper_set, config, "rl_scost")
        if r is not None:
            out.append(
                (
                    f"`{config}` RL w scost success >= 98 % on the paper's environments",
                    pct(r["success"]),
                    bool(r["success"] >= 0.98) if np.isfinite(r["success"]) else None,
                )
            )
    r = _row(table, heldout_set, "improved", "rl_scost")
    if r is not None:
        out.append(
            (
                "`improved` RL w scost success >= 95 % on held-out procedural maps",
                pct(r["success"]),
                bool(r["success"] >= 0.95) if np.isfinite(r["success"]) else None,
            )
        )
    for config in sorted(table["config"].unique()):
        for label in (paper_set, heldout_set):
            w, wo = _row(table, label, config, "rl_scost"), _row(table, label, config, "rl_noscost")
            if w is not None and wo is not None:
                known = bool(np.isfinite(w["asc"]) and np.isfinite(wo["asc"]))
                out.append(
                    (
                        f"`{config}` on {label}: ASC of RL w scost < RL w/o scost",
                        f"{fmt(w['asc'], 3)} vs {fmt(wo['asc'], 3)}",
                        bool(w["asc"] < wo["asc"]) if known else None,
                    )
                )
            s = _row(table, label, config, "search_scost")
            if w is not None and s is not None:
                ratio = w["amd_m"] / s["amd_m"] if s["amd_m"] > 0 else float("nan")
                out.append(
                    (
                        f"`{config}` on {label}: AMD of RL w scost within 1.2x of search w scost",
                        f"{fmt(w['amd_m'])} / {fmt(s['amd_m'])} = {fmt(ratio)}"
                        + ("x" if np.isfinite(ratio) else ""),
                        bool(ratio <= 1.2) if np.isfinite(ratio) else None,
                    )
                )
    r = _row(table, paper_set, "improved", "rl_scost")
    if r is not None:
        out.append(
            (
                "`improved` RL APT <= 5 ms per proposal (one core, crops included)",
                f"{fmt(1e3 * r['apt_s'])} ms",
                bool(r["apt_s"] <= 5e-3),
            )
        )
    return out
