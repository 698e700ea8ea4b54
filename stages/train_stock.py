"""Stage ``train-stock``: PPO stock-region policies, each configuration, w and w/o scost.

Builds, from the seed, a bank of training situations (Fig. 5's four training cases and
``train_stock.procedural_maps`` procedural maps) and a validation bank on procedural
maps of their own, then trains, for each configuration of ``train_stock.configs``, the
two reward variants of Table I. Writes, under ``<root>/stock/``:

* ``<config>/policy_scost.zip``, ``<config>/policy_noscost.zip``: SB3 zips plus the
  ``namo_policy.json`` entry the RL proposer loads (weights only);
* ``<config>/curve_<variant>.parquet`` and ``<config>/checkpoints/`` (two latest each);
* ``curves.parquet`` (every policy's curve) and ``training_curves.png``;
* ``meta.train-stock.json``.

Policies train ``train_stock.jobs`` at a time, one process each with
``train_stock.torch_threads`` torch threads: on two cores two single-thread processes
beat one two-thread process (oneDNN's threads contend with anything else running).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from namo_cli.artifacts import ArtifactPaths, write_parquet
from namo_cli.experiments.pool import report_progress, run_pool
from namo_cli.params import Params
from namo_cli.pipeline import write_meta
from namo_cli.progress import progress_bar
from namo_cli.stock.figures import save_training_curves
from namo_cli.stock.rl import policy_path
from namo_cli.stock.situations import (
    TRAINING_SCENES,
    SituationBank,
    build_bank,
    mixed_weights,
    named_contexts,
    procedural_contexts,
)
from namo_cli.stock.training import (
    PolicyConfig,
    resolve_config,
    save_policy,
    steps_to_valid,
    train_policy,
)

STAGE = "train-stock"
#: Seed-stream tags: the training and validation banks each have their own.
_TRAIN_STREAM, _VALID_STREAM = 0x73746F63, 0x76616C69
#: Procedural maps the validation bank draws on.
VALIDATION_MAPS = 30


def stock_dir(root: Path) -> Path:
    """``<root>/stock``."""
    return ArtifactPaths(Path(root)).stage_dir(STAGE)


def curve_path(root: Path, config: str, social: bool) -> Path:
    """``<root>/stock/<config>/curve_{scost,noscost}.parquet``."""
    return stock_dir(root) / config / f"curve_{'scost' if social else 'noscost'}.parquet"


def training_banks(
    params: Params, situations: int | None = None, advance: Any = None
) -> tuple[SituationBank, SituationBank]:
    """The training and validation banks, from ``params.seed``.

    Args:
        params: ``train_stock`` sizes, and what situations need.
        situations: Overrides ``train_stock.situations`` (tiny test budgets).
        advance: Progress callback, one call per situation.
    """
    tp = params.train_stock
    rng = np.random.default_rng([params.seed, _TRAIN_STREAM])
    named = named_contexts(TRAINING_SCENES, params)
    procedural = procedural_contexts(rng, tp.procedural_maps, params, "train")
    weights = mixed_weights(len(named), len(procedural), tp.training_scene_share)
    n = tp.situations if situations is None else situations
    bank = build_bank(named + procedural, n, rng, params, weights=weights, advance=advance)
    vrng = np.random.default_rng([params.seed, _VALID_STREAM])
    vcontexts = procedural_contexts(vrng, VALIDATION_MAPS, params, "valid")
    n_valid = min(tp.validation_situations, max(n, 1))
    return bank, build_bank(vcontexts, n_valid, vrng, params)


def _job_seed(seed: int, config: str, social: bool) -> int:
    tag = 1 if config == "paper" else 2
    return int(np.random.SeedSequence([seed, tag, int(social)]).generate_state(1)[0])


def _train_one(
    params: Params,
    root: Path,
    config: PolicyConfig,
    social: bool,
    steps: int,
    bank: SituationBank,
    bank_steps: np.ndarray,
    validation: tuple[SituationBank, np.ndarray],
    advance: Any,
) -> dict[str, Any]:
    """Train one policy and write its zip and curve; its summary."""
    out_dir = stock_dir(root) / config.name
    result = train_policy(
        config,
        social,
        bank,
        params,
        steps,
        _job_seed(params.seed, config.name, social),
        bank_steps=bank_steps,
        validation=validation,
        checkpoint_dir=out_dir / "checkpoints",
        advance=advance,
    )
    target = policy_path(root, config.name, social)
    save_policy(result.model, target, result.info)
    write_parquet(curve_path(root, config.name, social), result.curve)
    val = result.curve[result.curve["kind"] == "validation"]["validation_success"]
    return {
        "config": config.name,
        "variant": "scost" if social else "noscost",
        "steps": int(result.info.steps_trained),
        "wall_s": round(result.wall_s, 1),
        "steps_per_s": round(result.info.steps_trained / max(result.wall_s, 1e-9), 1),
        "validation_success": float(val.iloc[-1]) if len(val) else float("nan"),
        "policy": str(target.relative_to(root)),
    }


def _train_job(job: tuple) -> dict[str, Any]:
    """A pool task: train one policy, reporting PPO steps as progress."""
    return _train_one(*job, lambda n=1, **_: report_progress(n))


def _run_parallel(jobs: list[tuple], total: int, n_proc: int) -> list[dict[str, Any]]:
    """Run the training jobs ``n_proc`` at a time in the project's process pool."""
    results: list[dict[str, Any]] = []
    shown = 0
    with progress_bar("train-stock", total) as advance:

        def on_progress(now: int) -> None:
            nonlocal shown
            advance(max(now - shown, 0))
            shown = max(now, shown)

        run_pool(
            jobs,
            _train_job,
            lambda _job, result: results.append(result),
            workers=n_proc,
            on_progress=on_progress,
            max_restarts=0,
            name=STAGE,
        )
    return results


def run(
    params: Params,
    root: Path,
    configs: list[str] | None = None,
    steps: int | None = None,
    situations: int | None = None,
    jobs: int | None = None,
) -> dict[str, Any]:
    """Train the stock-region policies.

    Args:
        params: Validated parameters.
        root: Artifacts root.
        configs: Configurations to train (default ``train_stock.configs``).
        steps: Environment steps per policy (default each configuration's ``steps``).
        situations: Training bank size (default ``train_stock.situations``).
        jobs: Policies trained at once (default ``train_stock.jobs``); 1 = in this process.

    Returns:
        Summary: bank sizes, feasible shares, and per policy steps, wall time, speed and
        final validation success.
    """
    root = Path(root)
    paths = ArtifactPaths(root)
    names = list(configs or params.train_stock.configs)
    resolved = [resolve_config(params, name) for name in names]
    n_jobs = params.train_stock.jobs if jobs is None else jobs
    t0 = time.perf_counter()
    n_sit = params.train_stock.situations if situations is None else situations
    with progress_bar("situations", n_sit) as advance:
        bank, vbank = training_banks(params, situations, advance)
    bank_s = time.perf_counter() - t0
    job_list, total, feasible = [], 0, {}
    for config in resolved:
        bank_steps = steps_to_valid(bank, config)
        val_steps = steps_to_valid(vbank, config)
        feasible[config.name] = {
            "train": round(float((bank_steps >= 0).mean()), 3),
            "validation": round(float((val_steps >= 0).mean()), 3),
        }
        validation = (vbank, np.flatnonzero(val_steps >= 0))
        n_steps = config.section.steps if steps is None else steps
        for social in (True, False):
            job_list.append((params, root, config, social, n_steps, bank, bank_steps, validation))
            total += n_steps
    if n_jobs <= 1:
        results = []
        with progress_bar("train-stock", total) as advance:
            for job in job_list:
                results.append(_train_one(*job, advance))
    else:
        results = _run_parallel(job_list, total, n_jobs)
    curves = [
        pd.read_parquet(curve_path(root, c, s))
        for c in ("paper", "improved")
        for s in (True, False)
        if curve_path(root, c, s).exists()
    ]
    all_curves = pd.concat(curves, ignore_index=True)
    write_parquet(stock_dir(root) / "curves.parquet", all_curves)
    save_training_curves(all_curves, stock_dir(root) / "training_curves.png")
    summary = {
        "situations": len(bank),
        "validation_situations": len(vbank),
        "bank_s": round(bank_s, 1),
        "feasible_share": feasible,
        "policies": sorted(results, key=lambda r: (r["config"], r["variant"])),
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    outputs = [root / r["policy"] for r in results]
    outputs += [curve_path(root, r["config"], r["variant"] == "scost") for r in results]
    outputs += [stock_dir(root) / "curves.parquet", stock_dir(root) / "training_curves.png"]
    write_meta(paths, STAGE, params, [], outputs, summary)
    return summary
