"""Stage ``scene new``: a seeded procedural layout written as a scene file.

``namo scene new --seed K [generator options] --out PATH`` draws one layout of
:mod:`namo_cli.scenes.procedural` (rooms off a corridor, doors, furniture, boxes on the
shortest path) and writes it as a scene YAML that every command takes by its path
(``namo run --scene PATH``, ``namo benchmark --envs PATH``, ``generate-maps --scene PATH``).
The generator options are the ``maps.procedural`` parameters (``width_m``, ``boxes``,
...); an option given here overrides the parameter file for this call. The file records
the seed and the options under ``properties.generator``, so the layout can be drawn
again, and it is read back before the call returns: what is written is what loads.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import numpy as np

from namo_cli.errors import NamoInputError, SceneError
from namo_cli.params import Params, ProceduralParams, from_dict
from namo_cli.scenes.procedural import generate_scene
from namo_cli.scenes.raster import validate_scene
from namo_cli.scenes.scene import load_scene_file
from namo_cli.scenes.writer import write_scene_file

STAGE = "scene-new"
STREAM = 0x73636E65
"""Second word of the generator's seed sequence (``[seed, STREAM]``, "scne"): a layout
stream of its own, apart from generate-maps' ``proc_*`` layouts of the master seed."""


def scene_name_for(path: Path) -> str:
    """A scene name from a file name: its stem with every character outside
    ``[A-Za-z0-9_-]`` replaced by ``_``."""
    name = re.sub(r"[^A-Za-z0-9_-]", "_", Path(path).stem)
    return name or "scene"


def procedural_options(params: Params, options: dict[str, Any]) -> ProceduralParams:
    """``params.maps.procedural`` with ``options`` over it, validated like ``--set``.

    Raises:
        ParamsError: An unknown option, a mistyped or out-of-range value (one line naming
            ``maps.procedural.<option>``).
    """
    given = {k: v for k, v in options.items() if v is not None}
    merged = {**dataclasses.asdict(params.maps.procedural), **given}
    return from_dict(ProceduralParams, merged, prefix="maps.procedural.")


def run(
    params: Params,
    root: Path,
    seed: int,
    out_path: Path,
    name: str | None = None,
    **options: Any,
) -> dict[str, Any]:
    """Draw the layout of ``seed`` and write it to ``out_path``.

    Args:
        params: Validated parameters (``maps.procedural`` as defaults, ``robot.radius_m``
            and ``grid.resolution_m`` for the validity checks).
        root: Artifacts root (unused: the scene file goes where ``out_path`` says).
        seed: Layout seed; the same seed and options give the same scene.
        out_path: Scene file to write (``.yaml``); parent folders are made.
        name: Scene name; the file's stem (made an identifier) when None.
        **options: ``maps.procedural`` fields to override (``width_m=12.0``, ``boxes=2``);
            None values are ignored.

    Returns:
        Summary: scene name, path, seed, size, rooms, boxes, options.

    Raises:
        ParamsError: A bad generator option.
        SceneError: No valid layout for these options, or a bad name or path.
    """
    del root
    out_path = Path(out_path)
    if out_path.suffix not in (".yaml", ".yml"):
        raise SceneError(f"scene file {out_path}: give a file name ending in .yaml")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise NamoInputError(f"--seed must be a non-negative integer, got {seed!r}")
    proc = procedural_options(params, options)
    scene_name = name or scene_name_for(out_path)
    rng = np.random.default_rng([seed, STREAM])
    scene = generate_scene(
        rng,
        proc,
        name=scene_name,
        robot_radius_m=params.robot.radius_m,
        resolution_m=params.grid.resolution_m,
    )
    given = {k: v for k, v in options.items() if v is not None}
    generator = {"seed": seed, "options": given, "procedural": dataclasses.asdict(proc)}
    scene = dataclasses.replace(scene, properties={**scene.properties, "generator": generator})
    flags = " ".join(f"--{k.replace('_', '-')} {v}" for k, v in given.items())
    header = (
        f"Procedural layout written by `namo scene new --seed {seed}"
        f"{' ' + flags if flags else ''}`;\n"
        "properties.generator holds what draws it again. Coordinates in metres."
    )
    write_scene_file(scene, out_path, header=header)
    again = load_scene_file(out_path)
    if again != scene:  # pragma: no cover - the writer's round trip is tested
        raise AssertionError(f"{out_path} does not load back to the scene written")
    validate_scene(again, params.robot.radius_m, params.grid.resolution_m)
    return {
        "scene": scene_name,
        "path": str(out_path),
        "seed": seed,
        "size_m": [scene.width_m, scene.height_m],
        "rooms": scene.properties.get("rooms"),
        "boxes": len(scene.boxes),
        "static_rectangles": len(scene.static),
        "options": given,
    }
