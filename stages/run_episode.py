"""Stage ``run``: one episode on one scene with one strategy, and a picture of it.

Writes ``artifacts/runs/<scene>_<strategy>_seed<k>.png`` (like the paper's Fig. 7) and
the episode record as JSON beside it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from namo_cli.artifacts import ArtifactPaths, json_safe, write_json
from namo_cli.episode import run_episode, warm_up
from namo_cli.factory import make_proposer, make_strategy
from namo_cli.params import Params
from namo_cli.platforms.tiers import tier_spec
from namo_cli.scenes.raster import validate_scene
from namo_cli.scenes.registry import resolve_scene

STAGE = "run"


def run(
    params: Params,
    root: Path,
    scene: str,
    strategy: str,
    seed: int = 0,
    gui: bool = False,
    tier: str = "simple",
    animate: bool = False,
) -> dict[str, Any]:
    """Run one episode, write its picture and record; return the record as a dict.

    ``tier``: a registered tier (the realistic tier's files are named
    ``<scene>_<strategy>-realistic_seed<k>``). ``animate``: also write the episode as a
    GIF (and an MP4 where an encoder is installed) beside the picture.
    """
    paths = ArtifactPaths(root)
    the_scene = resolve_scene(scene)
    grid = validate_scene(the_scene, params.robot.radius_m, params.grid.resolution_m)
    spec = tier_spec(tier)
    the_strategy = make_strategy(strategy, params, root, tier)
    proposer = make_proposer(params, root)
    warm_up(params, removal=getattr(the_strategy, "may_remove", True))
    record = run_episode(
        the_scene, the_strategy, seed, params, proposer, gui=gui, tier=tier
    ).to_dict()
    from namo_cli.animation import AnimationConfig, animate_episode, save_final_frame

    label = the_strategy.name + spec.file_suffix.replace("_", "-")
    picture = paths.run_picture(the_scene.name, label, seed)
    p = spec.effective_params(params)
    config = AnimationConfig(
        lidar_rays=p.sensing.lidar_rays,
        lidar_range_m=p.sensing.lidar_range_m,
        detection_range_m=p.sensing.detection_range_m,
        robot_radius_m=p.robot.radius_m,
    )
    sizes = {b.name: (b.size_x_m, b.size_y_m) for b in the_scene.boxes}
    # The episode's last frame: drawn in milliseconds (matplotlib alone takes half a
    # second to start; `namo report` draws the Fig. 7 panels with it).
    still = dataclasses.replace(config, lidar_rays=0)  # no lidar fan in a still picture
    save_final_frame(record, grid.static, grid.spec, picture, box_sizes_m=sizes, config=still)
    write_json(paths.run_record(the_scene.name, label, seed), json_safe(record))
    record["picture"] = str(picture)
    if animate:
        written = animate_episode(
            record,
            grid.static,
            grid.spec,
            picture.with_suffix(".gif"),
            10,
            box_sizes_m=sizes,
            config=config,
        )
        record["animation"] = [str(w) for w in written]
    return record


def summary_line(record: dict[str, Any]) -> str:
    """One human-readable line about an episode."""
    head = f"{record['scene']} / {record['strategy']} / seed {record['seed']}"
    head += f" / {record.get('tier', 'simple')}: "
    real = record.get("extra") or {}
    extra = ""
    if "n_collisions" in real:
        extra = (
            f"; collisions {real.get('n_collisions', 0)}, loads {real.get('load_attempts', 0)}"
            f" ({real.get('load_failures', 0)} failed), slips {real.get('slips', 0)}"
        )
    if not record["success"]:
        return head + (
            f"FAILED ({record['failure_reason']}) after {record['execution_s']:.1f} s" + extra
        )
    acts = ", ".join(f"{d['box']}->{d['action']}" for d in record["decisions"]) or "no box met"
    return head + (
        f"total {record['total_s']:.2f} s = execution {record['execution_s']:.2f} s + "
        f"planning {record['planning_s']:.3f} s; decisions: {acts}" + extra
    )
