"""Stage ``eval-stock``: Table I on unseen situations, and the generalisation test.

Draws ``eval_stock.n`` situations with random start and goal on the Fig. 4 environments
(``pybullet_1``, ``pybullet_2``, never in training; the box has the scene's size) and
``eval_stock.heldout_n`` on held-out procedural maps (a seed stream of their own), runs
every proposer on every situation (RL of each trained configuration, search, sampling,
each w and w/o scost), and writes under ``<root>/stock/``:

* ``table1.parquet``: one row per (test set, configuration, method), the metrics of
  :mod:`namo_cli.stock.evaluation`;
* ``table1.md``: the tables beside the paper's Table I, the targets, the verdict;
* ``eval_records.parquet``: every proposal;
* ``footprints.png``: Fig. 6 (social cost maps, proposed poses);
* ``meta.eval-stock.json``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from namo_cli.artifacts import ArtifactPaths, write_parquet, write_text
from namo_cli.params import Params
from namo_cli.pipeline import write_meta
from namo_cli.progress import progress_bar
from namo_cli.stock.evaluation import (
    TABLE1_METHODS,
    block_markdown,
    fmt,
    paper_table1,
    pct,
    run_proposers,
    table1,
    targets,
)
from namo_cli.stock.figures import save_footprints
from namo_cli.stock.proposers import SamplingProposer, SearchProposer, StockProposer
from namo_cli.stock.rl import RLProposer, load_rl_proposer, policy_path
from namo_cli.stock.situations import (
    SituationBank,
    build_bank,
    named_contexts,
    procedural_contexts,
)
from namo_cli.stock.training import PolicyConfig, resolve_config, steps_to_valid

STAGE = "eval-stock"
PAPER_SET, HELDOUT_SET = "paper_envs", "heldout_procedural"
_PAPER_STREAM, _HELDOUT_STREAM = 0x74657374, 0x686F6C64


def baselines(params: Params) -> dict[str, StockProposer]:
    """Search and sampling, each w and w/o scost, from ``stock``'s parameters."""
    st = params.stock
    out: dict[str, StockProposer] = {}
    for social in (False, True):
        weight = st.social_weight_m if social else 0.0
        tag = "scost" if social else "noscost"
        out[f"search_{tag}"] = SearchProposer(st.search_window_px, weight)
        out[f"sampling_{tag}"] = SamplingProposer(
            st.sampling_n, st.search_window_px, weight, seed=params.seed
        )
    return out


def _config_of(params: Params, policy: RLProposer) -> PolicyConfig:
    """The configuration a policy was trained with (its file, not today's params)."""
    base = resolve_config(params, policy.info.config)
    return PolicyConfig(
        base.name, base.section, policy.info.step_px, policy.info.max_steps, policy.info.window_px
    )


def _markdown(
    table: pd.DataFrame,
    sets: dict[str, tuple[str, int]],
    configs: dict[str, PolicyConfig],
    meta: dict[str, Any],
) -> str:
    paper = paper_table1()
    out = [
        "# Table I: stock-region proposal (measured, beside the paper)",
        "",
        "AMD: mean distance from the box to the proposed pose [m]; ASC: mean social cost "
        "at the proposed pose; APT: mean wall time per proposal [ms] on one core, crops "
        "included; all three over the proposals found. *success*: share of the feasible "
        "situations (a valid pose within the policy's N moves, by exact breadth-first "
        "search) where a pose was found; *found*: share of all situations; *common*: AMD "
        "and ASC over the situations where all five methods found a pose. Search and "
        f"sampling cover a {meta['search_window_px']} px window around the box (the RL "
        "policy's reach with 2 px moves), w scost minimising distance + "
        f"{meta['social_weight_m']} m x social cost; sampling draws {meta['sampling_n']}. "
        "RL is the deterministic rollout of the policy (argmax; `maskable_ppo` policies "
        "never take a masked move), stopped at the first valid pose; it returns nothing "
        "at once when an exact breadth-first search (0.04 ms) shows no valid pose within "
        "N moves, since the rollout could not reach one (same outcome, less time).",
        "",
    ]
    for label, (title, n) in sets.items():
        if n == 0:
            continue
        out += [f"## {title} ({n} situations)", ""]
        for name, config in configs.items():
            block = table[(table["set"] == label) & (table["config"] == name)]
            if block.empty:
                continue
            r = block.iloc[0]
            out += [
                f"### configuration `{name}`: {config.section.algorithm}, encoder "
                f"`{config.section.encoder}`, {config.step_px} px moves, N = "
                f"{config.max_steps}, trained {meta['steps_trained'][name]} steps; "
                f"infeasible share {100 * r['infeasible_share']:.1f} % "
                f"({int(r['n_feasible'])} feasible of {int(r['n'])})",
                "",
                block_markdown(block, paper if label == PAPER_SET else {}),
                "",
            ]
    out += ["## Targets", "", "| target | measured | met |", "| --- | --- | --- |"]
    for target, measured, met in targets(table, PAPER_SET, HELDOUT_SET):
        mark = "n/a" if met is None else ("yes" if met else "**no**")
        out.append(f"| {target} | {measured} | {mark} |")
    out += ["", "## RL against search", ""]
    for label, (title, n) in sets.items():
        for name in configs:
            rl = table[
                (table["set"] == label)
                & (table["config"] == name)
                & (table["method"] == "rl_scost")
            ]
            se = table[
                (table["set"] == label)
                & (table["config"] == name)
                & (table["method"] == "search_scost")
            ]
            if rl.empty or se.empty or n == 0:
                continue
            a, b = rl.iloc[0], se.iloc[0]
            if not (np.isfinite(a["success"]) and np.isfinite(b["success"])):
                better = "no feasible situation"
            elif a["success"] == b["success"]:
                better = "as many"
            else:
                better = ("search" if b["success"] > a["success"] else "RL") + " finds more"
            out.append(
                f"- {title}, `{name}` (w scost): success RL {pct(a['success'])} vs "
                f"search {pct(b['success'])} ({better}); AMD on common cases RL "
                f"{fmt(a['amd_common_m'])} m vs search {fmt(b['amd_common_m'])} m; ASC on "
                f"common cases RL {fmt(a['asc_common'])} vs search {fmt(b['asc_common'])}; "
                f"APT RL {fmt(1e3 * a['apt_s'])} ms vs search {fmt(1e3 * b['apt_s'])} ms."
            )
    out += ["", meta["verdict"], ""]
    return "\n".join(out)


def _verdict(table: pd.DataFrame, config: str) -> str:
    rl = table[
        (table["set"] == PAPER_SET) & (table["config"] == config) & (table["method"] == "rl_scost")
    ]
    se = table[
        (table["set"] == PAPER_SET)
        & (table["config"] == config)
        & (table["method"] == "search_scost")
    ]
    if rl.empty or se.empty:
        return "No verdict: RL or search was not evaluated on the paper's environments."
    a, b = rl.iloc[0], se.iloc[0]
    if b["success"] >= a["success"] and b["apt_s"] <= a["apt_s"]:
        return (
            "**Verdict: search wins** on the paper's environments (it finds at least as many "
            "valid poses, and faster), against the paper's claim that RL is faster; "
            "`stock.proposer` stays `search` by default."
        )
    if a["success"] >= b["success"] and a["apt_s"] < b["apt_s"]:
        return (
            f"**Verdict: RL (`{config}`) wins** on the paper's environments (at least as many "
            "valid poses, faster); `--set stock.proposer=rl` uses it."
        )
    return (
        "**Verdict: mixed**: neither method is both as successful and as fast as the other "
        "(see the rows above); `stock.proposer` stays `search` by default."
    )


def run(
    params: Params,
    root: Path,
    n: int | None = None,
    heldout_n: int | None = None,
    configs: list[str] | None = None,
) -> dict[str, Any]:
    """Evaluate every proposer; write Table I, the records and Fig. 6.

    Args:
        params: Validated parameters.
        root: Artifacts root (policies are read from ``<root>/stock/``).
        n: Situations on the Fig. 4 environments (default ``eval_stock.n``).
        heldout_n: Situations on held-out procedural maps (default ``eval_stock.heldout_n``).
        configs: Configurations to evaluate (default ``train_stock.configs``).

    Returns:
        Summary: per set and configuration, the rows of Table I as plain data.

    Raises:
        MissingArtifactError: A policy file is missing (run ``namo train-stock``).
    """
    root = Path(root)
    paths = ArtifactPaths(root)
    ev = params.eval_stock
    n = ev.n if n is None else n
    heldout_n = ev.heldout_n if heldout_n is None else heldout_n
    names = list(configs or params.train_stock.configs)
    policies = {
        (name, social): load_rl_proposer(policy_path(root, name, social))
        for name in names
        for social in (True, False)
    }
    t0 = time.perf_counter()
    paper_ctx = named_contexts(ev.scenes, params, use_scene_box=True)
    rng = np.random.default_rng([params.seed, _PAPER_STREAM])
    banks: dict[str, SituationBank] = {PAPER_SET: build_bank(paper_ctx, n, rng, params)}
    if heldout_n > 0:
        hrng = np.random.default_rng([params.seed, _HELDOUT_STREAM])
        held_ctx = procedural_contexts(hrng, ev.heldout_maps, params, "heldout")
        banks[HELDOUT_SET] = build_bank(held_ctx, heldout_n, hrng, params)
    proposers: dict[str, StockProposer] = baselines(params)
    for (name, _social), policy in policies.items():
        proposers[f"{name}/{policy.name}"] = policy
    threads = torch.get_num_threads()
    torch.set_num_threads(ev.torch_threads)
    try:
        first = banks[PAPER_SET].situation(0)
        for proposer in proposers.values():  # warm-up: first calls pay for imports, JIT
            proposer.propose(first)
        with progress_bar("eval-stock", sum(len(b) for b in banks.values())) as advance:
            records_df = pd.concat(
                [run_proposers(b, proposers, label, advance) for label, b in banks.items()],
                ignore_index=True,
            )
    finally:
        torch.set_num_threads(threads)
    resolved = {name: _config_of(params, policies[(name, True)]) for name in names}
    rows = []
    for label, bank in banks.items():
        for name, config in resolved.items():
            feasible = steps_to_valid(bank, config) >= 0
            methods = {m: (f"{name}/{m}" if m.startswith("rl_") else m) for m in TABLE1_METHODS}
            methods["sampling_noscost"] = "sampling_noscost"
            rows.append(
                table1(records_df[records_df["set"] == label], feasible, methods, label, name)
            )
    table = pd.concat(rows, ignore_index=True)
    stock = paths.stage_dir(STAGE)
    write_parquet(stock / "table1.parquet", table)
    write_parquet(stock / "eval_records.parquet", records_df)
    sets = {
        PAPER_SET: (f"The paper's environments ({', '.join(ev.scenes)})", n),
        HELDOUT_SET: (
            f"Held-out procedural maps ({ev.heldout_maps} maps, generalisation)",
            heldout_n,
        ),
    }
    verdict_config = "improved" if "improved" in names else names[0]
    meta = {
        "search_window_px": params.stock.search_window_px,
        "social_weight_m": params.stock.social_weight_m,
        "sampling_n": params.stock.sampling_n,
        "verdict": _verdict(table, verdict_config),
        "steps_trained": {
            name: " / ".join(
                f"{policies[(name, social)].info.steps_trained:,} ({tag} scost)"
                for social, tag in ((True, "w"), (False, "w/o"))
            )
            for name in names
        },
    }
    write_text(stock / "table1.md", _markdown(table, sets, resolved, meta))
    bank = banks[PAPER_SET]
    boxes = pd.DataFrame(
        {
            "scene": [bank.scene_of(k) for k in range(len(bank))],
            "x_m": bank.box_pose[:, 0],
            "y_m": bank.box_pose[:, 1],
        }
    )
    drawn = [f"{name}/rl_{v}" for name in names for v in ("scost", "noscost")]
    drawn += ["search_scost", "sampling_scost"]
    paper_records = records_df[records_df["set"] == PAPER_SET]
    save_footprints(paper_ctx, paper_records, boxes, drawn, stock / "footprints.png")
    summary = {
        "n": n,
        "heldout_n": heldout_n,
        "wall_s": round(time.perf_counter() - t0, 1),
        "table1": table.round(4).to_dict(orient="records"),
        "verdict": meta["verdict"],
    }
    inputs = [policy_path(root, name, s) for name in names for s in (True, False)]
    outputs = [
        stock / f for f in ("table1.parquet", "table1.md", "eval_records.parquet", "footprints.png")
    ]
    write_meta(paths, STAGE, params, inputs, outputs, summary)
    return summary
