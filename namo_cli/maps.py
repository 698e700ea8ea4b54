"""Map records: a rasterised scene as one row of ``artifacts/maps/maps.parquet``.

A row holds the grid (bit-packed, with its shape), where it lies in the world, the
start and goal regions, the movable boxes, and the scene itself as YAML text, so that
later stages rebuild the exact scene, procedural ones included, from the parquet alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import yaml

from namo_cli.geometry.grid import GridSpec
from namo_cli.scenes.raster import SceneGrid
from namo_cli.scenes.scene import Scene, scene_from_dict

#: Columns of maps.parquet, in order.
MAP_COLUMNS: tuple[str, ...] = (
    "name",
    "kind",
    "description",
    "resolution_m",
    "height_px",
    "width_px",
    "origin_x_m",
    "origin_y_m",
    "width_m",
    "height_m",
    "static_bits",
    "static_cells",
    "start_x_min_m",
    "start_y_min_m",
    "start_x_max_m",
    "start_y_max_m",
    "goal_x_min_m",
    "goal_y_min_m",
    "goal_x_max_m",
    "goal_y_max_m",
    "n_boxes",
    "boxes",
    "shortest_path_m",
    "scene_yaml",
)


def pack_grid(grid: np.ndarray) -> bytes:
    """Bit-pack a ``(H, W) bool`` grid (row-major)."""
    return np.packbits(np.asarray(grid, dtype=bool).ravel()).tobytes()


def unpack_grid(data: bytes, shape: tuple[int, int]) -> np.ndarray:
    """Inverse of :func:`pack_grid`: the ``(H, W) bool`` grid."""
    bits = np.unpackbits(np.frombuffer(data, dtype=np.uint8), count=shape[0] * shape[1])
    return bits.reshape(shape).astype(bool)


def map_record(scene: Scene, grid: SceneGrid, shortest_path_m: float) -> dict[str, Any]:
    """One parquet row for a rasterised scene.

    Args:
        scene: The scene.
        grid: Its rasterisation.
        shortest_path_m: Length of the shortest static path between the region centres
            [m] (``nan`` when none), a quick check that the map is solvable.
    """
    s, g = scene.start_region, scene.goal_region
    return {
        "name": scene.name,
        "kind": scene.kind,
        "description": scene.description,
        "resolution_m": grid.spec.resolution_m,
        "height_px": grid.spec.shape[0],
        "width_px": grid.spec.shape[1],
        "origin_x_m": grid.spec.origin_x_m,
        "origin_y_m": grid.spec.origin_y_m,
        "width_m": scene.width_m,
        "height_m": scene.height_m,
        "static_bits": pack_grid(grid.static),
        "static_cells": int(grid.static.sum()),
        "start_x_min_m": s.x_min,
        "start_y_min_m": s.y_min,
        "start_x_max_m": s.x_max,
        "start_y_max_m": s.y_max,
        "goal_x_min_m": g.x_min,
        "goal_y_min_m": g.y_min,
        "goal_x_max_m": g.x_max,
        "goal_y_max_m": g.y_max,
        "n_boxes": len(scene.boxes),
        "boxes": [
            {
                "name": b.name,
                "x_m": b.x_m,
                "y_m": b.y_m,
                "size_x_m": b.size_x_m,
                "size_y_m": b.size_y_m,
                "yaw_rad": b.yaw_rad,
                "mass_kg": b.mass_kg,
            }
            for b in scene.boxes
        ],
        "shortest_path_m": shortest_path_m,
        "scene_yaml": yaml.safe_dump(scene.to_dict(), sort_keys=False),
    }


def maps_frame(records: list[dict[str, Any]]) -> pd.DataFrame:
    """The maps table from its rows, columns in :data:`MAP_COLUMNS` order."""
    return pd.DataFrame.from_records(records, columns=list(MAP_COLUMNS))


def grid_from_row(row: pd.Series | dict[str, Any]) -> tuple[GridSpec, np.ndarray]:
    """The grid spec and ``(H, W) bool`` static grid of one maps.parquet row."""
    shape = (int(row["height_px"]), int(row["width_px"]))
    spec = GridSpec(
        shape=shape,
        resolution_m=float(row["resolution_m"]),
        origin_x_m=float(row["origin_x_m"]),
        origin_y_m=float(row["origin_y_m"]),
    )
    return spec, unpack_grid(row["static_bits"], shape)


def scene_from_row(row: pd.Series | dict[str, Any]) -> Scene:
    """The scene of one maps.parquet row (a real map's image is re-read from its path)."""
    return scene_from_dict(yaml.safe_load(row["scene_yaml"]), source=f"maps.parquet:{row['name']}")
