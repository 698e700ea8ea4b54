"""Real maps as static scene parts: the ROS ``map_server`` occupancy image + YAML format.

A map_server YAML names an image and how to read it::

    image: office_map.pgm        # relative to the YAML file
    resolution: 0.05             # [m/px]
    origin: [0.0, 0.0, 0.0]      # world pose of the image's lower-left pixel [m, m, rad]
    occupied_thresh: 0.65
    free_thresh: 0.196
    negate: 0
    mode: trinary                # optional: trinary (default) | scale | raw

A pixel of value ``v`` (0..255, colour averaged) has occupancy probability
``p = (255 - v) / 255`` (``p = v / 255`` when ``negate``); in ``raw`` mode ``v`` itself is
the occupancy in percent and values above 100 are unknown. The cell is occupied when
``p > occupied_thresh``, free when ``p < free_thresh``, and unknown in between (as
map_server classifies it). For planning, unknown counts as obstacle: the robot must not
plan through space nobody has seen, so :class:`OccupancyImage.occupied` is "not free".

Image row 0 is the top of the picture (highest y); the grid convention
(``geometry/grid.py``) puts row 0 at the lowest y, so rows are flipped on reading.
A non-zero origin yaw is rejected: a rotated map would not stay axis-aligned on the
scene's grid (map_server's own consumers mostly ignore it too). Any origin, negative
included, is taken as is: the scene that holds the map places it with its own
``origin_m`` (the map frame's point at the scene's ``(0, 0)``) and refuses a map that
would leave its bounds, rather than cut it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from namo_cli.errors import SceneError
from namo_cli.scenes.occupancy import OccupancyImage

MAP_MODES: tuple[str, ...] = ("trinary", "scale", "raw")
_REQUIRED = ("image", "resolution", "origin", "occupied_thresh", "free_thresh", "negate")
_KNOWN = {*_REQUIRED, "mode"}


def _number(data: dict[str, Any], key: str, where: str) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise SceneError(f"{where}: '{key}' must be a finite number, got {value!r}")
    return float(value)


def read_map_pixels(image_path: Path, where: str) -> np.ndarray:
    """A map image as ``(H, W) float`` grey values in 0..255, row 0 at the top.

    Raises:
        SceneError: ``<where>: ...``: the image is missing or unreadable.
    """
    if not image_path.is_file():
        raise SceneError(f"{where}: map image {image_path} not found")
    from skimage import io

    try:
        pixels = np.asarray(io.imread(str(image_path)))
    except Exception as exc:  # any decoder fault (PIL, imageio) is a bad user file
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise SceneError(f"{where}: cannot read map image {image_path.name}: {reason}") from exc
    if pixels.dtype == np.uint16:
        values = pixels.astype(float) / 257.0
    elif pixels.dtype.kind == "f" and pixels.size and float(np.nanmax(pixels)) <= 1.0:
        # Float decoders (PNG through matplotlib) give 0..1.
        values = pixels.astype(float) * 255.0
    else:
        values = pixels.astype(float)
    if values.ndim == 3 and values.shape[2] in (3, 4):
        # map_server averages the colour channels and ignores alpha.
        values = values[:, :, :3].mean(axis=2)
    if values.ndim != 2 or values.size == 0 or not np.isfinite(values).all():
        raise SceneError(f"{where}: map image {image_path.name} is not a 2-D grey image")
    return values


def classify_pixels(
    values: np.ndarray, mode: str, negate: bool, occupied_thresh: float, free_thresh: float
) -> tuple[np.ndarray, np.ndarray]:
    """map_server's reading of grey values: which cells are occupied, which are free.

    Args:
        values: ``(H, W)`` grey values 0..255 (in ``raw`` mode: occupancy percent 0..100,
            above 100 unknown).
        mode: ``trinary``, ``scale`` or ``raw``.
        negate: Whether white means occupied.
        occupied_thresh: Occupied when the occupancy probability exceeds this.
        free_thresh: Free when the probability is below this.

    Returns:
        ``(occupied, free)``, two ``(H, W) bool``; cells in neither are unknown (in
        ``scale`` mode: of intermediate probability).
    """
    if mode == "raw":
        known = values <= 100.0
        p = np.clip(values, 0.0, 100.0) / 100.0
        return known & (p > occupied_thresh), known & (p < free_thresh)
    p = values / 255.0 if negate else (255.0 - values) / 255.0
    return p > occupied_thresh, p < free_thresh


def load_ros_map(yaml_path: Path) -> OccupancyImage:
    """Read a ROS map_server map (YAML + PGM/PNG) as a static obstacle image.

    Args:
        yaml_path: The map's YAML file; its ``image`` is resolved relative to it.

    Returns:
        The thresholded map: ``occupied`` is ``(H, W) bool`` with row 0 at the lowest y,
        True where the map is occupied or unknown.

    Raises:
        SceneError: One line for a missing file, a missing, unknown or malformed key, a
            non-zero origin yaw, or an unreadable image.
    """
    yaml_path = Path(yaml_path)
    where = f"map {yaml_path}"
    if not yaml_path.is_file():
        raise SceneError(f"{where} not found")
    try:
        data = yaml.safe_load(yaml_path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise SceneError(f"{where}: malformed YAML") from exc
    if not isinstance(data, dict):
        raise SceneError(f"{where}: a map_server YAML must be a mapping")
    unknown = sorted(set(data) - _KNOWN)
    if unknown:
        raise SceneError(f"{where}: unknown map key '{unknown[0]}'")
    for key in _REQUIRED:
        if key not in data:
            raise SceneError(f"{where}: missing map key '{key}'")
    if not isinstance(data["image"], str) or not data["image"]:
        raise SceneError(f"{where}: 'image' must be a file name, got {data['image']!r}")
    resolution = _number(data, "resolution", where)
    if resolution <= 0:
        raise SceneError(f"{where}: 'resolution' must be positive, got {resolution}")
    origin = data["origin"]
    if (
        not isinstance(origin, (list, tuple))
        or len(origin) != 3
        or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
            for v in origin
        )
    ):
        raise SceneError(f"{where}: 'origin' must be [x, y, yaw], got {origin!r}")
    if abs(float(origin[2])) > 1e-9:
        raise SceneError(f"{where}: a rotated map (origin yaw {origin[2]}) is not supported")
    occupied_thresh = _number(data, "occupied_thresh", where)
    free_thresh = _number(data, "free_thresh", where)
    if not 0.0 <= free_thresh <= occupied_thresh <= 1.0:
        raise SceneError(
            f"{where}: need 0 <= free_thresh <= occupied_thresh <= 1, "
            f"got {free_thresh} and {occupied_thresh}"
        )
    negate = data["negate"]
    if negate not in (0, 1) or isinstance(negate, float):
        raise SceneError(f"{where}: 'negate' must be 0 or 1, got {negate!r}")
    mode = data.get("mode", "trinary")
    if mode not in MAP_MODES:
        raise SceneError(f"{where}: 'mode' must be one of {list(MAP_MODES)}, got {mode!r}")
    image_path = Path(data["image"])
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    values = read_map_pixels(image_path, where)
    _occupied, free = classify_pixels(values, mode, bool(negate), occupied_thresh, free_thresh)
    # Unknown (and, in scale mode, uncertain) cells are obstacles for planning.
    return OccupancyImage(
        occupied=np.ascontiguousarray(~free[::-1]),
        resolution_m=resolution,
        origin_x_m=float(origin[0]),
        origin_y_m=float(origin[1]),
        source=str(yaml_path),
    )


def save_ros_map(
    yaml_path: Path,
    occupied: np.ndarray,
    resolution_m: float,
    origin_xy_m: tuple[float, float] = (0.0, 0.0),
    unknown: np.ndarray | None = None,
    image_suffix: str = ".pgm",
) -> Path:
    """Write a map_server image + YAML (trinary, the ROS defaults' thresholds).

    Occupied cells are written 0 (black), free 254, unknown 205, as ``map_saver`` does.

    Args:
        yaml_path: The YAML to write; the image goes beside it with ``image_suffix``.
        occupied: ``(H, W) bool``, row 0 at the lowest y (the grid convention).
        resolution_m: Pixel side [m/px].
        origin_xy_m: World position of the lower-left pixel's corner [m].
        unknown: Optional ``(H, W) bool`` of unknown cells (written grey).
        image_suffix: ``.pgm`` (binary, as map_saver) or ``.png`` (compressed: building
            maps of 900 x 900 px shrink from 0.8 MB to a few kB).

    Returns:
        The image path.
    """
    yaml_path = Path(yaml_path)
    occupied = np.asarray(occupied, dtype=bool)
    pixels = np.full(occupied.shape, 254, dtype=np.uint8)
    if unknown is not None:
        pixels[np.asarray(unknown, dtype=bool)] = 205
    pixels[occupied] = 0
    pixels = np.ascontiguousarray(pixels[::-1])
    h, w = pixels.shape
    if image_suffix not in (".pgm", ".png"):
        raise ValueError(f"image_suffix must be .pgm or .png, got {image_suffix!r}")
    image_path = yaml_path.with_suffix(image_suffix)
    if image_suffix == ".png":
        from skimage import io

        io.imsave(str(image_path), pixels, check_contrast=False)
    else:
        header = f"P5\n# namo map, {resolution_m} m/pixel\n{w} {h}\n255\n".encode("ascii")
        image_path.write_bytes(header + pixels.tobytes())
    # Written by hand to keep map_server's usual layout (origin as a flow list).
    yaml_path.write_text(
        f"image: {json.dumps(image_path.name)}\n"
        f"resolution: {float(resolution_m)!r}\n"
        f"origin: [{float(origin_xy_m[0])!r}, {float(origin_xy_m[1])!r}, 0.0]\n"
        "negate: 0\n"
        "occupied_thresh: 0.65\n"
        "free_thresh: 0.196\n"
        "mode: trinary\n",
        encoding="utf-8",
    )
    return image_path
