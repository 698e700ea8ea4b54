"""Stage ``report``: ``artifacts/report/report.md``, every table beside the paper's numbers.

Gathers Table I (``eval-stock``), the cost network's metrics (``train-cost``), Table II
and Table III (``benchmark``), each with the paper's values and the difference, and
draws or copies the figures next to it: total time per environment and strategy, the
three strategies on environment f (Fig. 7), the cost network's scatter plot and the
stock-region footprints (Fig. 6). The benchmark is required; a stage not run yet is a
line in the report saying which command makes it.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import pandas as pd

from namo_cli.artifacts import ArtifactPaths, atomic_path, read_parquet, write_text
from namo_cli.experiments.benchmark import record_from_row
from namo_cli.experiments.estimates import (
    errors_markdown,
    estimate_errors,
    estimate_pairs,
    plot_estimates,
)
from namo_cli.experiments.rest_paths import rest_path_markdown, rest_path_rows
from namo_cli.figures import save_strategy_panels, save_total_time_bars
from namo_cli.params import Params
from namo_cli.pipeline import write_meta
from namo_cli.platforms.tiers import TIERS, tier_spec
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.scenes.registry import resolve_scene
from namo_cli.tables import STRATEGY_LABELS, failure_counts, paper_tables

STAGE = "report"


def _diff(measured: float, paper: float | None) -> str:
    if paper is None or math.isnan(measured):
        return "-"
    return f"{measured - paper:+.1f}"


def _fmt(x: float, digits: int = 1) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def timing_comparison(summary: pd.DataFrame, tier: str, table: str) -> str:
    """Measured total time vs the paper's, per environment and strategy, with the difference."""
    paper = paper_tables()[table]
    lines = [
        "| env | strategy | measured total (s) | paper total (s) | difference (s) | success |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    for _, r in summary[summary["tier"] == tier].iterrows():
        entry = paper.get(r["strategy"], {}).get(r["scene"])
        paper_mean = None if entry is None else entry[0]
        lines.append(
            f"| {r['scene']} | {STRATEGY_LABELS.get(r['strategy'], r['strategy'])} "
            f"| {_fmt(r['total_mean_s'])} ± {_fmt(r['total_std_s'])} "
            f"| {'-' if entry is None else f'{entry[0]:.1f} ± {entry[1]:.1f}'} "
            f"| {_diff(r['total_mean_s'], paper_mean)} | {r['success_rate']:.0%} |"
        )
    return "\n".join(lines)


def cost_section(paths: ArtifactPaths) -> list[str]:
    """The cost network's metrics beside the paper's, per tier, if trained."""
    out = ["## Removal-time estimator (section IV-A.3 / IV-B.3)", ""]
    paper = paper_tables()["cost_estimation"]
    found = False
    for tier, paper_key in (("simple", "pybullet"), ("realistic", "gazebo")):
        path = paths.cost_metrics(tier_spec(tier).file_suffix)
        if not path.exists():
            continue
        found = True
        m = json.loads(path.read_text(encoding="utf-8"))
        p = paper[paper_key]
        out += [
            f"**{tier} tier** (paper: {paper_key})",
            "",
            "| metric | measured | paper |",
            "| --- | ---: | ---: |",
            f"| D_abs (s) | {_fmt(m.get('d_abs'), 2)} | {p['d_abs_s']} |",
            f"| D_avg (s) | {_fmt(m.get('d_avg'), 2)} | {p['d_avg_s']} |",
            f"| D_abs / D_avg | {_fmt(m.get('d_abs', math.nan) / m.get('d_avg', math.nan), 2)} "
            f"| {p['d_abs_s'] / p['d_avg_s']:.2f} |",
            f"| mean removal time (s) | {_fmt(m.get('mean_time_s'), 2)} | {p['mean_time_s']} |",
            f"| train / test samples | {m.get('n_train')} / {m.get('n_test')} "
            f"| {p['n_train']} / {p['n_test']} |",
            "",
        ]
    for tier in ("simple", "realistic"):
        table = paths.cost_estimators(tier_spec(tier).file_suffix).with_suffix(".md")
        if table.exists():
            found = True
            out += [
                table.read_text(encoding="utf-8").replace("# ", "**", 1).replace("\n", "**\n", 1)
            ]
    if not found:
        out += ["Not run yet: `namo collect-costs` then `namo train-cost` make it.", ""]
    return out


def _copy_figures(src_dir: Path, pattern: str, dst_dir: Path) -> list[str]:
    names = []
    for src in sorted(src_dir.glob(pattern)) if src_dir.exists() else []:
        with atomic_path(dst_dir / src.name) as tmp:
            shutil.copyfile(src, tmp)
        names.append(src.name)
    return names


def _embedded(table: Path) -> list[str]:
    """A stage's table file as report lines: its title dropped (the report has its own),
    its sections one level down."""
    body = table.read_text(encoding="utf-8").split("\n", 1)[-1]
    return [body.replace("\n## ", "\n### ").strip(), ""]


def run(params: Params, root: Path) -> dict[str, Any]:
    """Write report.md and its figures; return what went in."""
    paths = ArtifactPaths(root)
    out = paths.stage_dir(STAGE)
    bench_dir = paths.stage_dir("benchmark")
    episodes_path = bench_dir / "episodes.parquet"
    episodes = read_parquet(episodes_path, "benchmark")
    summary = read_parquet(bench_dir / "summary.parquet", "benchmark")
    lines = [
        "# namo: reproduction report",
        "",
        "Every table of the paper beside the values this run measured. Times in seconds: "
        "execution is simulated time, planning is the wall clock of the planning code; "
        "the pybullet tier stands for the paper's Pybullet experiments, the realistic "
        "tier (noise, slips) for its Gazebo ones.",
        "",
    ]
    table1 = paths.stage_dir("eval-stock") / "table1.md"
    lines += ["## Table I: stock-region proposal", ""]
    if table1.exists():
        body = table1.read_text(encoding="utf-8").split("\n", 1)[-1]
        lines += [body.strip(), ""]
    else:
        lines += ["Not run yet: `namo train-stock` then `namo eval-stock` make it.", ""]
    footprints = _copy_figures(paths.stage_dir("eval-stock"), "*footprint*.png", out)
    lines += [f"![stock-region footprints]({name})" for name in footprints] + [""]

    lines += cost_section(paths)
    lines += [
        f"![predicted vs true removal time]({n})"
        for n in _copy_figures(paths.stage_dir("train-cost"), "*scatter*.png", out)
        + _copy_figures(paths.stage_dir("train-cost"), "estimators*.png", out)
    ]
    lines += [""]

    figures = []
    for spec in TIERS.values():
        tier, table, title, md = spec.name, spec.table_id, spec.table_title, spec.table_file
        lines += [f"## {title}", ""]
        if not (summary["tier"] == tier).any():
            lines += [f"Not run yet: `namo benchmark --tier {tier}` makes it.", ""]
            continue
        lines += [timing_comparison(summary, tier, table), ""]
        lines += [
            f"Full table with planning time, regret and oracle agreement: `{md}` in "
            "`artifacts/benchmark/`.",
            "",
        ]
        lines += [failure_counts(episodes[episodes["tier"] == tier]).strip(), ""]
        bars = out / f"total_time_{tier}.png"
        save_total_time_bars(bars, summary, tier)
        figures.append(bars.name)
        lines += [f"![total time per environment and strategy]({bars.name})", ""]

    pairs = estimate_pairs(episodes)
    lines += [
        "## The decision's estimates against what happened (beyond the paper)",
        "",
        "At the first detection, `ours` predicts the time to goal by each option; the oracle "
        "plays both from the same detection on the same draw. MAE of each option's estimate, "
        "simulated time (target: <= 10 % of the realised time).",
        "",
        errors_markdown(estimate_errors(pairs)).strip(),
        "",
    ]
    if len(pairs):
        plot_estimates(pairs, out / "estimates.png")
        figures.append("estimates.png")
        lines += ["![predicted vs realised time to goal](estimates.png)", ""]

    # Does a removal keep the way open, and was the rest of the way what `ours` expected?
    rest = rest_path_markdown(
        rest_path_rows(episodes), "Tables II-III: the rest of the way after each removal"
    )
    if rest:
        lines += [rest.strip(), ""]

    f_rows = episodes[(episodes["scene"] == "f") & (episodes["tier"] == "simple")]
    if len(f_rows):
        seed = int(f_rows["seed"].min())
        chosen = [
            record_from_row(r)
            for _, r in f_rows[f_rows["seed"] == seed].iterrows()
            if r["strategy"] in ("bypass", "removal", "ours")
        ]
        order = {"bypass": 0, "removal": 1, "ours": 2}
        chosen.sort(key=lambda r: order[r["strategy"]])
        scene = resolve_scene("f")
        panels = out / "fig7_env_f.png"
        save_strategy_panels(
            panels, scene, rasterize_scene(scene, params.grid.resolution_m), chosen
        )
        figures.append(panels.name)
        lines += [
            "## Fig. 7: the strategies on environment f (two boxes)",
            "",
            f"![strategies on environment f, seed {seed}]({panels.name})",
            "",
        ]
    table4 = paths.stage_dir("benchmark") / "buildings" / "buildings.md"
    lines += ["## Table IV: buildings (beyond the paper)", ""]
    if table4.exists():
        lines += _embedded(table4)
    else:
        lines += [
            "Not run yet: `namo benchmark --envs buildings --name buildings --n 3` makes it.",
            "",
        ]
    table5 = paths.stage_dir("people") / "table5.md"
    lines += ["## Table V: among pedestrians (beyond the paper)", ""]
    if table5.exists():
        # Its own sections (whether the social cost reduces the delay imposed on people,
        # the delay model against the realised delays) come with it, one level down.
        lines += _embedded(table5)
        lines += [
            f"![the delay each stock pose imposes on passers-by]({name})"
            for name in _copy_figures(paths.stage_dir("people"), "fig_stock_delay.png", out)
        ] + [""]
    else:
        lines += ["Not run yet: `namo people` makes it.", ""]
    report = out / "report.md"
    write_text(report, "\n".join(lines) + "\n")
    result = {"report": str(report), "figures": figures + footprints}
    inputs = [
        episodes_path,
        *(
            p
            for p in (
                table1,
                table4,
                table5,
                *sorted(paths.stage_dir("train-cost").glob("metrics*.json")),
            )
            if p.exists()
        ),
    ]
    write_meta(paths, STAGE, params, inputs=inputs, outputs=[report], summary=result)
    return result
