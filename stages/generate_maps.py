"""Stage ``generate-maps``: every scene -> occupancy grid row + PNG preview.

Reads the shipped paper scenes (and any ``--scene`` files), adds ``maps.random_count``
procedural layouts, validates all of them before writing anything, then writes
``artifacts/maps/maps.parquet`` (one row per map, see :mod:`namo_cli.maps`), one
``<name>.png`` preview per map and ``meta.generate-maps.json``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from namo_cli.artifacts import ArtifactPaths, write_parquet
from namo_cli.errors import SceneError
from namo_cli.figures import save_map_preview
from namo_cli.geometry.astar import shortest_path
from namo_cli.geometry.inflate import inflate
from namo_cli.maps import map_record, maps_frame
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


def run(
    params: Params,
    root: Path,
    scenes: list[str] | None = None,
    random_count: int | None = None,
) -> dict[str, Any]:
    """Rasterise every scene into maps.parquet and previews.

    Args:
        params: Validated parameters.
        root: Artifacts root.
        scenes: Extra scene names or files, beside the paper's.
        random_count: Procedural layouts to add; ``None`` takes ``maps.random_count``.

    Returns:
        Summary: number of maps per kind and the written paths.
    """
    paths = ArtifactPaths(root)
    count = params.maps.random_count if random_count is None else random_count
    all_scenes = collect_scenes(params, list(scenes or []), count)
    res, radius = params.grid.resolution_m, params.robot.radius_m
    # Validate everything first: a bad scene must leave no half-written output.
    grids = [validate_scene(scene, radius, res) for scene in all_scenes]
    records = []
    with progress_bar("generate-maps", total=len(all_scenes)) as advance:
        for scene, grid in zip(all_scenes, grids, strict=True):
            path_xy = region_path(scene, grid, radius)
            length = float("nan")
            if path_xy is not None:
                length = float(np.hypot(*np.diff(path_xy, axis=0).T).sum())
            records.append(map_record(scene, grid, length))
            save_map_preview(paths.map_preview(scene.name), scene, grid, path_xy)
            advance()
    write_parquet(paths.maps_parquet, maps_frame(records))
    kinds: dict[str, int] = {}
    for scene in all_scenes:
        kinds[scene.kind] = kinds.get(scene.kind, 0) + 1
    outputs = [paths.maps_parquet] + [paths.map_preview(s.name) for s in all_scenes]
    summary = {
        "maps": len(all_scenes),
        "kinds": kinds,
        "parquet": str(paths.maps_parquet),
        "extra_scenes": list(scenes or []),
        "random_count": count,
    }
    write_meta(paths, STAGE, params, inputs=[], outputs=outputs, summary=summary)
    return summary
