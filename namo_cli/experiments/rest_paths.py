"""Does a removal keep the way open? The rest of the way after each removal, measured.

A removal is meant to clear the path: the stock pose is accepted only if, with the box
placed there, the planner still finds the way to the goal (:mod:`namo_cli.decision`,
:mod:`namo_cli.stock.known_space`). Physics decides where the box really ends, though:
pulled out of a doorway it can catch on the jamb and stay in it. Each successful removal
records three lengths [m], all planned by the robot's own grid planner at its own
clearance (:meth:`namo_cli.episode.EpisodeRunner._record_rest`):

- ``rest_path_m``: from where the robot stands after the removal, with the box where it
  lies (what the robot does next);
- ``rest_path_at_stock_m``: from the same place, with the box exactly at its stock pose;
- ``rest_predicted_m``: the decision's own rest, from the predicted drop-off (``ours``
  only: the classic strategies do not estimate one).

The growth of the first over the second is what the box's resting place costs; over
the third, how far the decision's estimate was from what followed. A box that re-blocks
the way is re-detected and decided again on the simple tier (``rest_redecided``).
"""

from __future__ import annotations

import json
import math
from typing import Any

import pandas as pd

#: Columns of :func:`rest_path_rows`.
REST_COLUMNS = (
    "tier",
    "scene",
    "strategy",
    "seed",
    "box",
    "slipped",
    "stock_error_m",
    "rest_path_m",
    "rest_path_at_stock_m",
    "rest_predicted_m",
    "rest_redecided",
)

#: A rest of the way this much longer than the reference counts as grown (issue 13: 10 %).
GROWTH_LIMIT = 0.10

#: A box this far from its stock pose [m] counts as left elsewhere (the removal samples'
#: ``collect_costs.stock_tolerance_m``).
OFF_STOCK_M = 0.10


def _length(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) else math.nan


def _stock_error_m(removal: dict[str, Any]) -> float:
    if "stock_error_m" in removal:
        return _length(removal["stock_error_m"])
    (fx, fy, *_), (sx, sy) = removal["box_final"], removal["stock_xy_m"]
    return math.hypot(fx - sx, fy - sy)


def rest_path_rows(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per successful removal of ``episodes`` (a benchmark's episodes.parquet)
    that recorded its rest of the way; a missing path is ``inf``, no estimate ``nan``."""
    rows = []
    for ep in episodes.itertuples(index=False):
        for removal in json.loads(ep.removals_json):
            if not removal.get("success") or "rest_path_m" not in removal:
                continue
            lengths = [
                math.inf if removal[key] is None else _length(removal[key])
                for key in ("rest_path_m", "rest_path_at_stock_m")
            ]
            rows.append(
                (
                    ep.tier,
                    ep.scene,
                    ep.strategy,
                    int(ep.seed),
                    removal["box"],
                    bool(removal.get("slipped", False)),
                    _stock_error_m(removal),
                    *lengths,
                    _length(removal.get("rest_predicted_m")),
                    bool(removal.get("rest_redecided", False)),
                )
            )
    return pd.DataFrame(rows, columns=list(REST_COLUMNS))


def growth(longer: pd.Series, reference: pd.Series) -> pd.Series:
    """Relative growth ``longer / reference - 1``: ``inf`` where no path is left, ``nan``
    where no reference exists (the box at its stock pose blocks the way as well)."""
    grown = longer / reference - 1.0
    grown[(reference <= 0.0) & (longer <= 0.0)] = 0.0
    grown[~reference.map(math.isfinite)] = math.nan
    return grown


def rest_path_summary(rows: pd.DataFrame) -> pd.DataFrame:
    """Per (tier, strategy): removals, how many left no path, how many grew more than
    :data:`GROWTH_LIMIT` against the stock pose and against the decision's estimate
    (slips counted apart), how many came out that much shorter than estimated (the
    estimate planned a longer way than the one the removal left), and the largest
    growths."""
    out = []
    for (tier, strategy), g in rows.groupby(["tier", "strategy"], sort=True):
        vs_stock = growth(g["rest_path_m"], g["rest_path_at_stock_m"])
        vs_predicted = growth(g["rest_path_m"], g["rest_predicted_m"])
        grown = vs_stock > GROWTH_LIMIT
        out.append(
            {
                "tier": tier,
                "strategy": strategy,
                "removals": len(g),
                "off_stock": int((g["stock_error_m"] > OFF_STOCK_M).sum()),
                "no_path": int((~g["rest_path_m"].map(math.isfinite)).sum()),
                "grown_vs_stock": int(grown.sum()),
                "grown_vs_stock_slipped": int((grown & g["slipped"]).sum()),
                "max_growth_vs_stock": float(vs_stock.max()) if vs_stock.notna().any() else 0.0,
                "estimated": int(vs_predicted.notna().sum()),
                "grown_vs_predicted": int((vs_predicted > GROWTH_LIMIT).sum()),
                "shorter_than_predicted": int((vs_predicted < -GROWTH_LIMIT).sum()),
                "max_growth_vs_predicted": float(vs_predicted.max())
                if vs_predicted.notna().any()
                else math.nan,
                "redecided": int(g["rest_redecided"].sum()),
            }
        )
    return pd.DataFrame(out)


def _pct(value: float) -> str:
    if math.isnan(value):
        return "-"
    return "no path" if math.isinf(value) else f"{100.0 * value:+.1f} %"


def rest_path_markdown(
    rows: pd.DataFrame, title: str = "The rest of the way after each removal"
) -> str:
    """The summary as a markdown section headed ``title`` (empty when no removal recorded
    its rest)."""
    if rows.empty:
        return ""
    summary = rest_path_summary(rows)
    limit = f"{100.0 * GROWTH_LIMIT:.0f} %"
    lines = [
        "",
        f"## {title}",
        "",
        "Planned from where the robot stands after each successful removal, with the box "
        "where it lies, against the same plan with the box exactly at its stock pose and "
        f"against the decision's estimate (`ours`). Grown: more than {limit} longer "
        f"(slips in brackets); shorter: more than {limit} shorter than estimated; "
        "re-decided: the box was left in the way and decided again.",
        "",
        "| tier | strategy | removals | off stock | no path | grown vs stock pose | largest | "
        "estimated | grown vs estimate | largest | shorter | re-decided |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in summary.itertuples(index=False):
        lines.append(
            f"| {r.tier} | {r.strategy} | {r.removals} | {r.off_stock} | {r.no_path} | "
            f"{r.grown_vs_stock} ({r.grown_vs_stock_slipped}) | {_pct(r.max_growth_vs_stock)} | "
            f"{r.estimated} | {r.grown_vs_predicted} | {_pct(r.max_growth_vs_predicted)} | "
            f"{r.shorter_than_predicted} | {r.redecided} |"
        )
    return "\n".join(lines) + "\n"
