"""The ``namo`` command line: parse, load parameters, call ``stages.<x>.run``; nothing else.

Every stage of DESIGN.md section 1 is a command. A user mistake (bad parameters, unknown
scene, missing artifact) is one line on stderr, ``namo: error: ...``, and exit code 2.
"""

from __future__ import annotations

import gc
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import typer

from namo_cli.errors import EXIT_BAD_INPUT, NamoInputError
from namo_cli.params import Params, describe, load_params

app = typer.Typer(
    name="namo",
    help="Navigation among movable obstacles with total-time optimisation: the paper's "
    "pipeline, stage by stage (see README.md).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@dataclass(frozen=True)
class Context:
    """What the global options give every command."""

    params_path: Path | None
    overrides: tuple[str, ...]
    artifacts: Path
    seed: int | None
    profile: str | None

    def params(self) -> Params:
        overrides = self.overrides
        if self.seed is not None:
            overrides = (*overrides, f"seed={self.seed}")
        return load_params(self.params_path, overrides, self.profile)


def _fail(message: str) -> None:
    typer.echo(f"namo: error: {message}", err=True)
    raise typer.Exit(EXIT_BAD_INPUT)


def _context(ctx: typer.Context) -> Context:
    obj = ctx.obj
    assert isinstance(obj, Context)
    return obj


def _run_stage(ctx: typer.Context, fn: Any, **kwargs: Any) -> dict[str, Any]:
    c = _context(ctx)
    try:
        return fn(c.params(), c.artifacts, **kwargs)
    except NamoInputError as exc:
        _fail(str(exc))
    except KeyboardInterrupt:
        typer.echo(
            "namo: interrupted; the previous artifacts are intact (writes are atomic)", err=True
        )
        raise typer.Exit(130) from None
    raise AssertionError("unreachable")  # pragma: no cover


def _print_summary(summary: dict[str, Any]) -> None:
    typer.echo(json.dumps(summary, indent=2, sort_keys=True, default=str))


@app.callback()
def main_options(
    ctx: typer.Context,
    params: Annotated[
        Path | None,
        typer.Option(
            "--params",
            help="Parameter file (default: ./params.yaml if present, else the built-in "
            "defaults, which equal the shipped params.yaml).",
        ),
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set", help="Override one parameter, dotted key: --set robot.speed_mps=0.4."
        ),
    ] = None,
    artifacts: Annotated[
        Path, typer.Option("--artifacts", help="Root directory of every artifact.")
    ] = Path("artifacts"),
    seed: Annotated[int | None, typer.Option("--seed", help="Master seed (params: seed).")] = None,
    profile: Annotated[
        str | None,
        typer.Option(
            "--profile",
            help="paper (params.yaml as is) | quick (small budgets, NOT the paper's scale).",
        ),
    ] = None,
    verbose: Annotated[
        bool,
        typer.Option("--verbose", help="Show the physics engine's own output (banner, warnings)."),
    ] = False,
) -> None:
    """Global options, shared by every stage."""
    if verbose:
        from namo_cli.quiet import import_pybullet_quietly

        import_pybullet_quietly(verbose=True)
    # An explicit --params must exist; without one, ./params.yaml is used when present.
    params_path = params
    if params_path is None and Path("params.yaml").is_file():
        params_path = Path("params.yaml")
    ctx.obj = Context(params_path, tuple(set_ or ()), artifacts, seed, profile)


@app.command("generate-maps")
def generate_maps(
    ctx: typer.Context,
    scene: Annotated[
        list[str] | None,
        typer.Option("--scene", help="Extra scene file (or shipped name), beside the paper's."),
    ] = None,
    random: Annotated[
        int | None,
        typer.Option(
            "--random", min=0, help="Procedural layouts to add (params: maps.random_count)."
        ),
    ] = None,
) -> None:
    """Rasterise every scene into artifacts/maps/maps.parquet and PNG previews."""
    from stages import generate_maps as stage

    _print_summary(_run_stage(ctx, stage.run, scenes=scene, random_count=random))


def _configs(text: str | None) -> list[str] | None:
    if text is None:
        return None
    return ["paper", "improved"] if text == "both" else [t.strip() for t in text.split(",")]


_CONFIG_HELP = "paper | improved | both (params: train_stock.configs)."


@app.command("train-stock")
def train_stock(
    ctx: typer.Context,
    config: Annotated[str | None, typer.Option("--config", help=_CONFIG_HELP)] = None,
    steps: Annotated[
        int | None, typer.Option("--steps", min=1, help="PPO steps per policy (params: steps).")
    ] = None,
    jobs: Annotated[
        int | None, typer.Option("--jobs", min=1, help="Policies trained at once.")
    ] = None,
) -> None:
    """Train the PPO stock-region policies, with and without social cost (Table I)."""
    from stages import train_stock as stage

    _print_summary(_run_stage(ctx, stage.run, configs=_configs(config), steps=steps, jobs=jobs))


@app.command("eval-stock")
def eval_stock(
    ctx: typer.Context,
    n: Annotated[
        int | None,
        typer.Option(
            "--n", min=1, help="Test situations on Fig. 4's scenes (params: eval_stock.n)."
        ),
    ] = None,
    heldout_n: Annotated[
        int | None,
        typer.Option("--heldout-n", min=1, help="Held-out procedural situations."),
    ] = None,
    config: Annotated[str | None, typer.Option("--config", help=_CONFIG_HELP)] = None,
) -> None:
    """Compare RL, search and sampling stock-region proposers (Table I, Fig. 6)."""
    from stages import eval_stock as stage

    _print_summary(_run_stage(ctx, stage.run, n=n, heldout_n=heldout_n, configs=_configs(config)))


_TIER_HELP = "simple | realistic (params: collect_costs.tier)."


def _tier_override(ctx: typer.Context, tier: str | None) -> None:
    """``--tier X`` is ``--set collect_costs.tier=X``: the dataset and the network per tier."""
    if tier is not None:
        c = _context(ctx)
        ctx.obj = Context(
            c.params_path,
            (*c.overrides, f"collect_costs.tier={tier}"),
            c.artifacts,
            c.seed,
            c.profile,
        )


@app.command("collect-costs")
def collect_costs(
    ctx: typer.Context,
    n: Annotated[
        int | None,
        typer.Option("--n", min=1, help="Samples wanted in the dataset (params: collect_costs.n)."),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option("--workers", min=1, help="Processes (params: collect_costs.workers)."),
    ] = None,
    tier: Annotated[str | None, typer.Option("--tier", help=_TIER_HELP)] = None,
    executor: Annotated[str, typer.Option("--executor", help="local | ray.")] = "local",
    address: Annotated[
        str | None, typer.Option("--address", help="Ray cluster address (with --executor ray).")
    ] = None,
) -> None:
    """Run real removals in pybullet into the removal-time dataset (resumable)."""
    from stages import collect_costs as stage

    _tier_override(ctx, tier)
    _print_summary(
        _run_stage(ctx, stage.run, n=n, workers=workers, executor=executor, address=address)
    )


@app.command("train-cost")
def train_cost(
    ctx: typer.Context,
    epochs: Annotated[
        int | None,
        typer.Option("--epochs", min=1, help="Training epochs (params: train_cost.epochs)."),
    ] = None,
    tier: Annotated[str | None, typer.Option("--tier", help=_TIER_HELP)] = None,
) -> None:
    """Train the CNN removal-time estimator; D_abs vs D_avg, cross-validation."""
    from stages import train_cost as stage

    _tier_override(ctx, tier)
    _print_summary(_run_stage(ctx, stage.run, epochs=epochs))


@app.command("benchmark")
def benchmark(
    ctx: typer.Context,
    strategies: Annotated[
        str | None,
        typer.Option("--strategies", help="Comma-separated (params: benchmark.strategies)."),
    ] = None,
    envs: Annotated[
        str | None,
        typer.Option("--envs", help="Comma-separated scenes (params: benchmark.envs(_realistic))."),
    ] = None,
    n: Annotated[
        int | None,
        typer.Option(
            "--n",
            min=1,
            help="Episodes per env and strategy (params: benchmark.n; 1 for a family set).",
        ),
    ] = None,
    tier: Annotated[str, typer.Option("--tier", help="simple (Table II) | realistic.")] = "simple",
    workers: Annotated[
        int | None, typer.Option("--workers", min=1, help="Processes (params: benchmark.workers).")
    ] = None,
    executor: Annotated[str, typer.Option("--executor", help="local | ray.")] = "local",
    address: Annotated[
        str | None, typer.Option("--address", help="Ray cluster address (with --executor ray).")
    ] = None,
    name: Annotated[
        str | None,
        typer.Option(
            "--name",
            help="A named benchmark (e.g. --envs borderline --name borderline): its own "
            "table under artifacts/benchmark/<name>/, apart from Tables II and III.",
        ),
    ] = None,
) -> None:
    """Run the strategies on the evaluation scenes, resumably (Tables II and III)."""
    from stages import benchmark as stage

    _print_summary(
        _run_stage(
            ctx,
            stage.run,
            strategies=strategies,
            envs=envs,
            n=n,
            tier=tier,
            workers=workers,
            executor=executor,
            address=address,
            name=name,
        )
    )


@app.command("people")
def people(
    ctx: typer.Context,
    envs: Annotated[
        str | None,
        typer.Option("--envs", help="Comma-separated scenes (params: people_bench.envs)."),
    ] = None,
    n: Annotated[
        int | None,
        typer.Option("--n", min=1, help="Episodes per cell (params: people_bench.n)."),
    ] = None,
    strategies: Annotated[
        str | None,
        typer.Option("--strategies", help="Comma-separated (params: people_bench.strategies)."),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option("--workers", min=1, help="Processes (params: people_bench.workers)."),
    ] = None,
) -> None:
    """Strategies among pedestrians, and what each stock pose costs them (Table V)."""
    from stages import people as stage

    _print_summary(
        _run_stage(ctx, stage.run, envs=envs, n=n, strategies=strategies, workers=workers)
    )


@app.command("report")
def report(ctx: typer.Context) -> None:
    """Write artifacts/report/report.md: every table beside the paper's, with figures."""
    from stages import report as stage

    _print_summary(_run_stage(ctx, stage.run))


@app.command("run")
def run_episode(
    ctx: typer.Context,
    scene: Annotated[str, typer.Option("--scene", help="Scene name (e.g. b) or scene file.")],
    strategy: Annotated[
        str,
        typer.Option(
            "--strategy",
            help="bypass | removal | ours | oracle, or a plug-in package.module:Class.",
        ),
    ] = "removal",
    seed: Annotated[
        int | None, typer.Option("--seed", help="Seed of the start/goal draw (default: 0).")
    ] = None,
    gui: Annotated[
        bool, typer.Option("--gui", help="Watch in pybullet's GUI (needs a display).")
    ] = False,
    tier: Annotated[str, typer.Option("--tier", help="simple | realistic.")] = "simple",
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the record as one JSON object.")
    ] = False,
    animate: Annotated[
        bool,
        typer.Option("--animate", help="Also write the episode as a GIF (and MP4 if possible)."),
    ] = False,
) -> None:
    """Run one episode on one scene with one strategy, and draw it (artifacts/runs/)."""
    from namo_cli.artifacts import json_safe
    from stages import run_episode as stage

    c = _context(ctx)
    episode_seed = seed if seed is not None else (c.seed if c.seed is not None else 0)
    record = _run_stage(
        ctx,
        stage.run,
        scene=scene,
        strategy=strategy,
        seed=episode_seed,
        gui=gui,
        tier=tier,
        animate=animate,
    )
    if as_json:
        typer.echo(json.dumps(json_safe(record), sort_keys=True))
    else:
        typer.echo(stage.summary_line(record))
        typer.echo(f"picture: {record['picture']}")
        for path in record.get("animation", []):
            typer.echo(f"animation: {path}")


@app.command("repro")
def repro(
    ctx: typer.Context,
    force: Annotated[
        list[str] | None,
        typer.Option("--force", help="Rerun this stage and what depends on it (repeatable)."),
    ] = None,
) -> None:
    """Run every stage in order, skipping the up-to-date ones (see `namo status`)."""
    from stages import repro as stage

    result = _run_stage(ctx, stage.run, force=force)
    for name, info in result["stages"].items():
        extra = f" ({info['why']})" if info.get("why") else ""
        secs = f" in {info['seconds']} s" if "seconds" in info else ""
        typer.echo(f"{name:26s} {info['status']}{secs}{extra}")
    if result["profile"] != "paper":
        typer.echo(f"profile: {result['profile']} (small budgets, NOT the paper's scale)")


@app.command("status")
def status(ctx: typer.Context) -> None:
    """List each stage as up to date, stale (and why) or missing."""
    from stages import repro as stage

    c = _context(ctx)
    try:
        rows = stage.status(c.params(), c.artifacts)
    except NamoInputError as exc:
        _fail(str(exc))
    for row in rows:
        why = f"  ({row['why']})" if row["why"] else ""
        typer.echo(f"{row['stage']:26s} {row['status']}{why}")


@app.command("import-scene")
def import_scene(
    ctx: typer.Context,
    source: Annotated[
        Path,
        typer.Argument(
            help="A namosim scenario (.svg, or the .yaml naming map_yaml) or a ROS "
            "map_server map (.yaml)."
        ),
    ],
    out: Annotated[
        Path, typer.Option("--out", help="Scene file to write (.yaml); a map image goes beside it.")
    ],
    name: Annotated[
        str | None, typer.Option("--name", help="Scene name (default: from the file name).")
    ] = None,
) -> None:
    """Convert a floor plan (namosim scenario, ROS map) into a scene file every command takes."""
    from stages import import_scene as stage

    _print_summary(_run_stage(ctx, stage.run, source=source, out=out, name=name))


scene_app = typer.Typer(help="Scene files: write new ones.", no_args_is_help=True)
app.add_typer(scene_app, name="scene")


@scene_app.command("new")
def scene_new(
    ctx: typer.Context,
    seed: Annotated[
        int, typer.Option("--seed", min=0, help="Layout seed: same seed and options, same scene.")
    ],
    out: Annotated[Path, typer.Option("--out", help="Scene file to write (.yaml).")],
    name: Annotated[
        str | None, typer.Option("--name", help="Scene name (default: the file's stem).")
    ] = None,
    width_m: Annotated[
        float | None, typer.Option("--width-m", help="Layout width [m] (maps.procedural).")
    ] = None,
    height_m: Annotated[
        float | None, typer.Option("--height-m", help="Layout height [m] (maps.procedural).")
    ] = None,
    boxes: Annotated[
        int | None, typer.Option("--boxes", help="Movable boxes on the shortest path.")
    ] = None,
    corridor_width_min_m: Annotated[
        float | None, typer.Option("--corridor-width-min-m", help="Narrowest corridor [m].")
    ] = None,
    corridor_width_max_m: Annotated[
        float | None, typer.Option("--corridor-width-max-m", help="Widest corridor [m].")
    ] = None,
    door_width_m: Annotated[
        float | None, typer.Option("--door-width-m", help="Door opening [m].")
    ] = None,
    clutter_max: Annotated[
        int | None, typer.Option("--clutter-max", help="At most this many furniture blocks.")
    ] = None,
) -> None:
    """Write a seeded procedural layout (rooms, corridor, doors, boxes) as a scene file."""
    from stages import scene_new as stage

    options = {
        "width_m": width_m,
        "height_m": height_m,
        "boxes": boxes,
        "corridor_width_min_m": corridor_width_min_m,
        "corridor_width_max_m": corridor_width_max_m,
        "door_width_m": door_width_m,
        "clutter_max": clutter_max,
    }
    _print_summary(_run_stage(ctx, stage.run, seed=seed, out_path=out, name=name, **options))


@app.command("train-decision")
def train_decision(
    ctx: typer.Context,
    steps: Annotated[int, typer.Option("--steps", min=1, help="PPO steps (decisions).")] = 1280,
    eval_episodes: Annotated[
        int, typer.Option("--eval-episodes", min=1, help="Held-out episodes of the comparison.")
    ] = 90,
) -> None:
    """Train a bypass-or-remove policy on namo/Decision-v0 (beyond the paper)."""
    from stages import train_decision as stage

    _print_summary(_run_stage(ctx, stage.run, steps=steps, eval_episodes=eval_episodes))


@app.command("calibrate-drive")
def calibrate_drive(
    ctx: typer.Context,
    n: Annotated[
        int | None, typer.Option("--n", min=1, help="Layouts per family (calibrate_drive.n).")
    ] = None,
    workers: Annotated[
        int | None, typer.Option("--workers", min=1, help="Worker processes (default: CPUs).")
    ] = None,
) -> None:
    """Time the realistic drive against its noise-free rollout on development layouts
    (the value of realistic.traverse_slowdown)."""
    from stages import calibrate_drive as stage

    _print_summary(_run_stage(ctx, stage.run, n=n, workers=workers))


@app.command("params")
def show_params(ctx: typer.Context) -> None:
    """List every parameter with its value in force and what it means."""
    c = _context(ctx)
    try:
        values = c.params().to_dict()
    except NamoInputError as exc:
        _fail(str(exc))
    for key, _default, doc in describe():
        node: Any = values
        for part in key.split("."):
            node = node[part]
        typer.echo(f"{key} = {json.dumps(node)}    # {doc}")


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except NamoInputError as exc:  # raised outside a stage, e.g. while parsing options
        typer.echo(f"namo: error: {exc}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    finally:
        # The process ends here: exempt what it built from the collector's passes at
        # interpreter exit, which walk every object the imports made to free memory the
        # OS takes back anyway (a third of a second after `namo run`). Every artifact is
        # written atomically before this point.
        gc.freeze()


if __name__ == "__main__":
    main()
