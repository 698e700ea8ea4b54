"""Stage ``generate-maps``: every scene -> occupancy grid row + PNG preview.

Reads the shipped paper scenes (and any ``--scene`` files), adds ``maps.random_count``
procedural layouts, validates all of them before writing anything, then writes
``artifacts/maps/maps.parquet`` (one row per map, see :mod:`namo_cli.maps`), one
``<name>.png`` preview per map and ``meta.generate-maps.json``.

The table is merged, not replaced: a scene added by an earlier call's ``--scene`` stays
(its row kept, or rebuilt from its ``scene_yaml`` when the grid resolution changed) until
a call names another scene of the same name or passes ``replace=True``. The paper's
scenes and the ``proc_*`` layouts (drawn from the master seed, ``maps.random_count`` of
them) are this call's alone. Previews the stage made earlier for maps no longer in the
table are deleted, so the folder holds one preview per row.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from namo_cli.artifacts import ArtifactPaths, write_parquet
from namo_cli.errors import SceneError
from namo_cli.figures import save_map_preview
from namo_cli.geometry.astar import shortest_path
from namo_cli.geometry.inflate import inflate
from namo_cli.maps import MAP_COLUMNS, map_record, maps_frame, scene_from_row
from namo_cli.params import Params
from namo_cli.pipeline import write_meta
from namo_cli.progress import progress_bar
from namo_cli.scenes.procedural import generate_scene
from namo_cli.scenes.raster import SceneGrid, nearest_free_cell, validate_scene
from namo_cli.scenes.registry import PAPER_SCENES, resolve_scene
from namo_cli.scenes.scene import Scene

STAGE = "generate-maps"


def collect_scenes(params: Params, extra_scenes: list[str], random_count: int) -> list[Scene]:
    """The paper's scenes, the extra scene files, and ``random_count`` procedural ones.

    Raises:
        SceneError: An extra scene is unknown or malformed, or two scenes share a name.
    """
    scenes = [resolve_scene(name) for name in PAPER_SCENES]
    scenes += [resolve_scene(ref) for ref in extra_scenes]
    rng = np.random.default_rng([params.seed, 0x6D617073])  # "maps": a stream of its own
    scenes += [
        generate_scene(
            rng,
            params.maps.procedural,
            name=f"proc_{i:03d}",
            robot_radius_m=params.robot.radius_m,
            resolution_m=params.grid.resolution_m,
        )
        for i in range(random_count)
    ]
    seen: set[str] = set()
    for scene in scenes:
        if scene.name in seen:
            raise SceneError(f"two scenes are named '{scene.name}'; scene names must be unique")
        seen.add(scene.name)
    return scenes


def region_path(scene: Scene, grid: SceneGrid, robot_radius_m: float) -> np.ndarray | None:
    """Shortest static path [m] ``(N, 2)`` between the start and goal region centres."""
    free = ~inflate(grid.static, robot_radius_m, grid.spec.resolution_m)
    start = nearest_free_cell(free, grid.spec, *scene.start_region.center, within=grid.start_region)
    goal = nearest_free_cell(free, grid.spec, *scene.goal_region.center, within=grid.goal_region)
    if start is None or goal is None:
        return None
    path = shortest_path(free, start, goal, grid.spec.resolution_m)
    return None if path is None else grid.spec.cells_to_world(path.cells)


def _previous(paths: ArtifactPaths) -> tuple[pd.DataFrame | None, set[str], set[Path]]:
    """The table an earlier call left, its random layouts' names, and the previews it made.

    A missing or unreadable table counts as none (it is then replaced, as the summary
    says); without a meta record, every PNG in the stage's folder counts as its own and
    every ``proc_<k>`` row of kind procedural as a random layout.
    """
    old = None
    if paths.maps_parquet.exists():
        try:
            old = pd.read_parquet(paths.maps_parquet, engine="pyarrow")
        except Exception:  # a corrupt table: rebuilt from this call's scenes
            old = None
        if old is not None and list(old.columns) != list(MAP_COLUMNS):
            old = None
    random_names: set[str] = set()
    previews: set[Path] = set()
    meta = paths.meta(STAGE)
    folder = paths.maps_parquet.parent
    try:
        record = json.loads(meta.read_text(encoding="utf-8"))
        random_names = set(record.get("summary", {}).get("random_names", []))
        previews = {paths.root / o for o in record.get("outputs", []) if o.endswith(".png")}
    except (OSError, ValueError, AttributeError):
        previews = set(folder.glob("*.png")) if folder.is_dir() else set()
        if old is not None:
            random_names = {
                str(n)
                for n, k in zip(old["name"], old["kind"], strict=True)
                if k == "procedural" and re.fullmatch(r"proc_\d{3}", str(n))
            }
    return old, random_names, previews


def run(
    params: Params,
    root: Path,
    scenes: list[str] | None = None,
    random_count: int | None = None,
    replace: bool = False,
) -> dict[str, Any]:
    """Rasterise every scene into maps.parquet (merged with the earlier table) and previews.

    Args:
        params: Validated parameters.
        root: Artifacts root.
        scenes: Extra scene names or files, beside the paper's.
        random_count: Procedural layouts to add; ``None`` takes ``maps.random_count``.
        replace: Start from an empty table instead of merging into the earlier one.

    Returns:
        Summary: number of maps per kind, the maps kept from earlier calls, the previews
        deleted, and the written paths.
    """
    paths = ArtifactPaths(root)
    count = params.maps.random_count if random_count is None else random_count
    all_scenes = collect_scenes(params, list(scenes or []), count)
    res, radius = params.grid.resolution_m, params.robot.radius_m
    old, old_random, old_previews = _previous(paths)
    fresh = {s.name for s in all_scenes}
    kept_rows: list[dict[str, Any]] = []
    rebuilt: list[Scene] = []
    if old is not None and not replace:
        for row in old.to_dict("records"):
            name = str(row["name"])
            if name in fresh or name in old_random or name in PAPER_SCENES:
                continue
            if float(row["resolution_m"]) == res:
                kept_rows.append(row)
            else:
                rebuilt.append(scene_from_row(row))
    # Validate everything first: a bad scene must leave no half-written output.
    todo = all_scenes + rebuilt
    grids = [validate_scene(scene, radius, res) for scene in todo]
    records = []
    with progress_bar("generate-maps", total=len(todo)) as advance:
        for scene, grid in zip(todo, grids, strict=True):
            path_xy = region_path(scene, grid, radius)
            length = float("nan")
            if path_xy is not None:
                length = float(np.hypot(*np.diff(path_xy, axis=0).T).sum())
            records.append(map_record(scene, grid, length))
            save_map_preview(paths.map_preview(scene.name), scene, grid, path_xy)
            advance()
    n_paper = len(PAPER_SCENES)
    # Paper scenes first, then the extra scenes (earlier calls' before this call's), then
    # the random layouts.
    n_extra = len(all_scenes) - n_paper - count
    ordered = (
        records[:n_paper]
        + kept_rows
        + records[len(all_scenes) :]
        + records[n_paper : n_paper + n_extra]
        + records[n_paper + n_extra : len(all_scenes)]
    )
    write_parquet(paths.maps_parquet, maps_frame(ordered))
    names = [str(r["name"]) for r in ordered]
    current = {paths.map_preview(n) for n in names}
    stale = sorted(p for p in old_previews if p not in current and p.is_file())
    for preview in stale:
        preview.unlink()
    kinds: dict[str, int] = {}
    for row in ordered:
        kinds[str(row["kind"])] = kinds.get(str(row["kind"]), 0) + 1
    outputs = [paths.maps_parquet, *sorted(current)]
    summary = {
        "maps": len(ordered),
        "kinds": kinds,
        "parquet": str(paths.maps_parquet),
        "extra_scenes": list(scenes or []),
        "random_count": count,
        "random_names": [s.name for s in all_scenes[n_paper + n_extra :]],
        "kept": [str(r["name"]) for r in kept_rows] + [s.name for s in rebuilt],
        "replaced": bool(replace or old is None),
        "previews_deleted": [p.name for p in stale],
    }
    write_meta(paths, STAGE, params, inputs=[], outputs=outputs, summary=summary)
    return summary
