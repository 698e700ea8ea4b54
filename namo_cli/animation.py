"""Episodes to watch: a GIF (and an MP4 where an encoder exists) of a recorded episode.

Frames are drawn straight onto palette-indexed arrays (numpy + Pillow's ImageDraw), so no
colour quantisation is needed and the GIF is streamed frame by frame, each frame cropped
to what changed since the previous one: a 60 s episode renders in a few seconds and the
memory held is one frame, whatever the episode's length.

Each frame shows the static map (black), the boxes at their pose at that time (green),
the lidar fan cast at render time on the static grid plus the box footprints (yellow;
rays that touch a box within detection range end in a magenta dot), the path in force
(orange, the part ahead of the robot), the trajectory so far (purple), the robot (blue
disc), the start (ring), the goal (red square) and chosen stock poses (cyan squares).
Decisions are captions in a strip below the map, one line each, so they never overlap
each other or the map; the map carries only a dot where each was taken.

Record fields read (an :class:`~namo_cli.episode.EpisodeRecord` as a dict):

* always: ``trajectory_xy_m`` ``(N, 2)`` [m], ``execution_s`` [s], ``start_xy_m``,
  ``goal_xy_m``, ``boxes_initial``/``boxes_final`` ``{name: [x, y, yaw]}``,
  ``decisions`` (``t_s``, ``robot_xy_m``, ``box``, ``action``, ``reason``,
  ``bypass_time_s``, ``removal_time_s``, ``stock_xy_m``, optional ``removal_failure``),
  ``removals`` (``box``, ``execution_s``, ``box_final``), and for the header ``scene``,
  ``strategy``, ``seed``, ``success``, ``total_s``, ``failure_reason``;
* when present (else the fallback in brackets):
  ``trajectory_t_s`` ``(N,)`` simulated time of each trajectory sample [s] (spread
  evenly over ``[0, execution_s]``);
  ``trajectory_yaw_rad`` ``(N,)`` robot heading [rad] (no heading tick);
  ``people_tracks`` ``{"t_s": [...], "xy_m": [[[x, y], ...], ...]}`` (pedestrians, drawn
  as discs with their tracks so far; optional);
  ``box_trajectories`` ``{name: [[t_s, x, y, yaw], ...]}`` sampled with the trajectory
  (each removed box slides linearly from its pose to ``box_final`` over the removal's
  ``execution_s`` from its decision's ``t_s``; others stay until the last frame);
  ``paths`` ``[{"t_s": t, "xy_m": [[x, y], ...]}, ...]``, the path in force from each
  time on, ``[]`` for none (``initial_path_xy_m`` until the first decision, then none);
  ``box_sizes_m`` ``{name: [size_x, size_y]}`` [m] (the ``box_sizes_m`` argument, else
  :attr:`AnimationConfig.default_box_size_m`).
"""

from __future__ import annotations

import contextlib
import logging
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numba
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from namo_cli.artifacts import atomic_path
from namo_cli.geometry.grid import GridSpec, rasterize_rectangle

log = logging.getLogger(__name__)

#: Palette colours (RGB) of what frames draw; a test finds the robot by its colour.
COLOURS: dict[str, tuple[int, int, int]] = {
    "free": (255, 255, 255),
    "static": (0, 0, 0),
    "box": (44, 160, 44),
    "box_edge": (20, 90, 20),
    "path": (255, 127, 14),
    "trajectory": (148, 103, 189),
    "robot": (31, 119, 180),
    "robot_edge": (10, 50, 90),
    "start": (120, 170, 220),
    "goal": (214, 39, 40),
    "stock": (23, 190, 207),
    "decision": (60, 60, 60),
    "person": (140, 86, 75),
    "person_track": (205, 170, 160),
    "hit": (227, 27, 160),
    "strip": (242, 242, 242),
}
_INDEX = {name: k for k, name in enumerate(COLOURS)}
_LIT = 128  # palette bit: the same colour under the lidar fan
_FAN_RGB, _FAN_ALPHA = np.array([255, 214, 60]), 0.45
_RAMP = 16  # anti-aliasing levels of caption text, from the strip's grey to the ink
_TEXT_RAMP = 32  # first palette index of the ordinary ink ramp
_NEW_RAMP = _TEXT_RAMP + _RAMP  # the newest caption's ink ramp
_INK = {_TEXT_RAMP: (35, 35, 35), _NEW_RAMP: (190, 30, 20)}


def _palette() -> np.ndarray:
    pal = np.zeros((256, 3), dtype=float)
    for name, k in _INDEX.items():
        pal[k] = COLOURS[name]
    strip = np.array(COLOURS["strip"], dtype=float)
    for first, ink in _INK.items():
        w = np.linspace(0.0, 1.0, _RAMP)[:, None]
        pal[first : first + _RAMP] = (1 - w) * strip + w * np.array(ink)
    pal[_LIT:] = (1 - _FAN_ALPHA) * pal[:_LIT] + _FAN_ALPHA * _FAN_RGB
    return pal.round().astype(np.uint8)


PALETTE = _palette()
"""``(256, 3) uint8``: the RGB of every palette index a frame uses."""


@dataclass(frozen=True)
class AnimationConfig:
    """How an episode is animated (defaults give <= 640 px wide frames at real time).

    Attributes:
        max_width_px: Frame width [px] (a multiple of 16, for video encoders).
        max_map_height_px: Tallest the map may be drawn [px].
        speed: Simulated seconds per second of video.
        max_frames: Longest animation; a longer episode plays faster to fit.
        hold_end_s: The last frame is held this long [s of video].
        lidar_rays: Rays of the drawn fan (the simulator's lidar: 360).
        lidar_range_m: Their range [m].
        detection_range_m: A ray that touches a box within this range marks it [m].
        robot_radius_m: Drawn robot radius [m].
        person_radius_m: Drawn pedestrian radius [m] (``people_tracks`` of a record).
        caption_lines: Decisions shown at once (the newest ones).
        font_px: Caption font size [px].
        default_box_size_m: Side of a box whose size is not given [m].
    """

    max_width_px: int = 640
    max_map_height_px: int = 480
    speed: float = 1.0
    max_frames: int = 1200
    hold_end_s: float = 1.0
    lidar_rays: int = 360
    lidar_range_m: float = 5.0
    detection_range_m: float = 2.0
    robot_radius_m: float = 0.25
    person_radius_m: float = 0.25
    caption_lines: int = 3
    font_px: int = 12
    default_box_size_m: float = 0.4


# ---------------------------------------------------------------------- the timeline


def _f(value: Any) -> float:
    return math.nan if value is None else float(value)


def _rows(value: Any, width: int) -> np.ndarray:
    """``(N, width)`` floats from a list of rows or a parquet round trip's arrays of arrays."""
    if value is None or len(value) == 0:
        return np.zeros((0, width))
    return np.asarray([np.asarray(r, dtype=float) for r in value], dtype=float).reshape(-1, width)


def _end_s(record: Mapping[str, Any]) -> float:
    ends = [_f(record.get("execution_s", 0.0))]
    ends += [float(t) for t in record.get("trajectory_t_s", [])[-1:]]
    boxes = record.get("box_trajectories") or {}
    ends += [float(tr[-1][0]) for tr in boxes.values() if len(tr)]
    finite = [e for e in ends if math.isfinite(e)]
    return max(finite, default=0.0)


@dataclass(frozen=True)
class _Timeline:
    """Where everything is at any time of one recorded episode."""

    end_s: float
    robot_t: np.ndarray  # (N,) [s]
    robot_xy: np.ndarray  # (N, 2) [m]
    robot_yaw: np.ndarray | None  # (N,) [rad]
    boxes: dict[str, tuple[np.ndarray, np.ndarray]]  # name -> (K,) [s], (K, 3) poses
    sizes: dict[str, tuple[float, float]]
    paths: list[tuple[float, np.ndarray]]  # (t_s, (M, 2)), by time
    decisions: list[dict[str, Any]]  # by time
    people_t: np.ndarray | None = None  # (T,) [s], pedestrians' samples
    people_xy: np.ndarray | None = None  # (T, P, 2) [m]

    def people_at(self, t: float) -> np.ndarray:
        """``(P, 2)`` pedestrians at ``t`` [m] (linear between samples)."""
        assert self.people_t is not None and self.people_xy is not None
        ts, xy = self.people_t, self.people_xy
        k = int(np.searchsorted(ts, t, side="right"))
        if k == 0 or k == len(ts):
            return xy[0 if k == 0 else -1]
        w = (t - ts[k - 1]) / max(ts[k] - ts[k - 1], 1e-12)
        return xy[k - 1] + w * (xy[k] - xy[k - 1])

    def robot_at(self, t: float) -> tuple[float, float]:
        return (
            float(np.interp(t, self.robot_t, self.robot_xy[:, 0])),
            float(np.interp(t, self.robot_t, self.robot_xy[:, 1])),
        )

    def box_at(self, name: str, t: float) -> tuple[float, float, float]:
        ts, poses = self.boxes[name]
        k = int(np.searchsorted(ts, t, side="right"))
        if k == 0 or k == len(ts):
            x, y, yaw = poses[0 if k == 0 else -1]
            return float(x), float(y), float(yaw)
        w = (t - ts[k - 1]) / max(ts[k] - ts[k - 1], 1e-12)
        a, b = poses[k - 1], poses[k]
        turn = (b[2] - a[2] + math.pi) % (2 * math.pi) - math.pi
        return (
            float(a[0] + w * (b[0] - a[0])),
            float(a[1] + w * (b[1] - a[1])),
            float(a[2] + w * turn),
        )

    def path_at(self, t: float) -> np.ndarray:
        current = np.zeros((0, 2))
        for t0, xy in self.paths:
            if t0 > t + 1e-9:
                break
            current = xy
        return current


def _box_keyframes(record: Mapping[str, Any], end_s: float) -> dict[str, tuple]:
    """Fallback box motion: each removal slides its box over the removal's duration."""
    initial = record.get("boxes_initial", {})
    final = record.get("boxes_final", {})
    frames = {n: [(0.0, list(p))] for n, p in initial.items()}
    pending = [d for d in record.get("decisions", []) if d.get("action") == "remove"]
    pending = [d for d in pending if not d.get("removal_failure")]
    for rem in record.get("removals", []):
        name = rem["box"]
        k = next((i for i, d in enumerate(pending) if d["box"] == name), None)
        t0 = _f(pending.pop(k)["t_s"]) if k is not None else 0.0
        t1 = t0 + max(_f(rem.get("execution_s", 0.0)), 0.0)
        key = frames.setdefault(name, [(0.0, list(rem["box_final"]))])
        key += [(max(t0, key[-1][0]), key[-1][1]), (max(t1, t0), list(rem["box_final"]))]
    for name, pose in final.items():
        key = frames.setdefault(name, [(0.0, list(pose))])
        if not np.allclose(key[-1][1], pose, atol=1e-4):
            # Moved but not by a recorded removal (a push): shown only at the end.
            key += [(max(end_s - 1e-6, key[-1][0]), key[-1][1]), (end_s, list(pose))]
    return {
        n: (np.array([t for t, _ in k]), np.array([p for _, p in k], dtype=float))
        for n, k in frames.items()
    }


def _timeline(
    record: Mapping[str, Any], box_sizes_m: Mapping[str, Sequence[float]] | None, default: float
) -> _Timeline:
    end_s = _end_s(record)
    xy = _rows(record.get("trajectory_xy_m"), 2)
    if len(xy) == 0:
        xy = _rows([record["start_xy_m"]], 2)
    t = record.get("trajectory_t_s")
    if t is not None and len(t) == len(xy):
        robot_t = np.asarray(t, dtype=float)
    else:
        robot_t = np.linspace(0.0, end_s, len(xy))
    yaw = record.get("trajectory_yaw_rad")
    yaw = np.asarray(yaw, dtype=float) if yaw is not None and len(yaw) == len(xy) else None
    if record.get("box_trajectories"):
        boxes = {}
        for name, rows in record["box_trajectories"].items():
            arr = _rows(rows, 4)
            boxes[name] = (arr[:, 0], arr[:, 1:])
    else:
        boxes = _box_keyframes(record, end_s)
    sizes_in = dict(record.get("box_sizes_m") or {}) | dict(box_sizes_m or {})
    sizes = {n: tuple(map(float, sizes_in.get(n, (default, default)))) for n in boxes}
    decisions = sorted(record.get("decisions", []), key=lambda d: _f(d.get("t_s", 0.0)))
    if "paths" in record:
        paths = [(float(p["t_s"]), _rows(p["xy_m"], 2)) for p in record["paths"]]
    else:
        paths = [(0.0, _rows(record.get("initial_path_xy_m"), 2))]
        if decisions:
            paths.append((_f(decisions[0]["t_s"]), np.zeros((0, 2))))
    paths.sort(key=lambda p: p[0])
    people = record.get("people_tracks") or {}
    people_t = people_xy = None
    if people.get("t_s") and people.get("xy_m"):
        people_t = np.asarray(people["t_s"], dtype=float)
        people_xy = np.asarray(people["xy_m"], dtype=float).reshape(len(people_t), -1, 2)
    return _Timeline(end_s, robot_t, xy, yaw, boxes, sizes, paths, decisions, people_t, people_xy)


def frame_times(
    record: Mapping[str, Any], fps: int = 10, config: AnimationConfig | None = None
) -> np.ndarray:
    """``(F,)`` simulated time shown by each frame [s]: every ``speed / fps`` s up to the
    episode's end (the last frame exactly at the end), then the end held ``hold_end_s``."""
    cfg = config or AnimationConfig()
    end_s = _end_s(record)
    dt = cfg.speed / fps
    n = math.ceil(end_s / dt - 1e-9) + 1
    hold = round(cfg.hold_end_s * fps)
    if n + hold > cfg.max_frames:
        n = max(cfg.max_frames - hold, 2)
        dt = end_s / (n - 1)
    play = np.minimum(np.arange(n) * dt, end_s)
    return np.concatenate([play, np.full(hold, end_s)])


def frame_count(
    record: Mapping[str, Any], fps: int = 10, config: AnimationConfig | None = None
) -> int:
    """Number of frames :func:`animate_episode` writes for ``record``."""
    return len(frame_times(record, fps, config))


# ---------------------------------------------------------------------- the layout


@dataclass(frozen=True)
class FrameLayout:
    """Where the map and the caption strip lie in a frame.

    Attributes:
        width_px: Frame width [px].
        height_px: Frame height [px] (a multiple of 16).
        map_left_px: Column of the map's left edge [px].
        map_width_px: Drawn map width [px].
        map_height_px: Drawn map height [px]; the map starts at row 0.
        scale_px_per_m: Drawing scale [px/m].
        line_px: Height of one caption line [px]; the strip starts at ``map_height_px``.
        origin_xy_m: World point at the map's lower-left corner [m].
    """

    width_px: int
    height_px: int
    map_left_px: int
    map_width_px: int
    map_height_px: int
    scale_px_per_m: float
    line_px: int
    origin_xy_m: tuple[float, float]

    def to_px(self, x_m: Any, y_m: Any) -> tuple[Any, Any]:
        """Frame ``(column, row)`` [px] of world point(s) ``(x_m, y_m)`` [m] (+y drawn up);
        floats or arrays alike."""
        u = self.map_left_px + (np.asarray(x_m) - self.origin_xy_m[0]) * self.scale_px_per_m
        v = self.map_height_px - (np.asarray(y_m) - self.origin_xy_m[1]) * self.scale_px_per_m
        return u, v

    def points(self, xy_m: np.ndarray) -> list[float]:
        """``(N, 2)`` world points [m] as Pillow's flat ``[u0, v0, u1, v1, ...]`` [px]."""
        xy_m = np.asarray(xy_m, dtype=float).reshape(-1, 2)
        return np.column_stack(self.to_px(xy_m[:, 0], xy_m[:, 1])).ravel().tolist()


def _font(cfg: AnimationConfig) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    return ImageFont.load_default(size=cfg.font_px)


def frame_layout(spec: GridSpec, config: AnimationConfig | None = None) -> FrameLayout:
    """The layout of every frame of an episode on the grid ``spec``."""
    cfg = config or AnimationConfig()
    h, w = spec.shape
    width_m, height_m = w * spec.resolution_m, h * spec.resolution_m
    frame_w = 16 * max(cfg.max_width_px // 16, 1)
    scale = min(frame_w / width_m, cfg.max_map_height_px / height_m)
    map_w, map_h = min(round(width_m * scale), frame_w), round(height_m * scale)
    line = _font(cfg).getbbox("Ag|")[3] + 5
    frame_h = 16 * math.ceil((map_h + line * (cfg.caption_lines + 1) + 4) / 16)
    return FrameLayout(
        frame_w,
        frame_h,
        (frame_w - map_w) // 2,
        map_w,
        map_h,
        scale,
        line,
        (spec.origin_x_m, spec.origin_y_m),
    )


# ---------------------------------------------------------------------- drawing


def _corners(pose: Sequence[float], size: Sequence[float]) -> np.ndarray:
    """``(4, 2)`` corners [m] of a box at ``pose`` ``(x, y, yaw)`` of sides ``size``."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * np.asarray(size) / 2.0
    return local @ np.array([[c, s], [-s, c]]) + [x, y]


def _seconds(value: Any) -> str:
    v = _f(value)
    return "n/a" if math.isnan(v) else ("inf" if math.isinf(v) else f"{v:.1f} s")


def _caption(k: int, d: Mapping[str, Any]) -> str:
    text = f"{k}. t={_f(d.get('t_s')):.1f} s  {d.get('box')}: {d.get('action')}"
    text += f"  (bypass {_seconds(d.get('bypass_time_s'))}, "
    text += f"removal {_seconds(d.get('removal_time_s'))})"
    if d.get("removal_failure"):
        text += f"; removal not planned ({d['removal_failure']})"
        text += ", bypassed" if d.get("fallback") == "bypass" else ""
    return text + (f"  {d['reason']}" if d.get("reason") else "")


@numba.njit(cache=True)
def _march(labels, u0, v0, dirs, step, max_cells, ranges, hit):
    """March each ray in ``step``-cell steps to the first non-zero label (cell units).

    ``labels`` is padded with a border of obstacle, so every ray stops on the grid.
    """
    h, w = labels.shape
    for k in range(dirs.shape[0]):
        du, dv = dirs[k, 0] * step, dirs[k, 1] * step
        d, u, v = 0.0, u0, v0
        ranges[k], hit[k] = max_cells, 0
        while d < max_cells:
            d += step
            u += du
            v += dv
            col = min(max(int(math.floor(u)), 0), w - 1)
            row = min(max(int(math.floor(v)), 0), h - 1)
            if labels[row, col] != 0:
                ranges[k], hit[k] = min(d, max_cells), labels[row, col]
                break


class _Renderer:
    """Draws the frames of one episode as palette-index arrays."""

    def __init__(
        self,
        record: Mapping[str, Any],
        static: np.ndarray,
        spec: GridSpec,
        box_sizes_m: Mapping[str, Sequence[float]] | None,
        cfg: AnimationConfig,
    ) -> None:
        self.record, self.spec, self.cfg = record, spec, cfg
        self.tl = _timeline(record, box_sizes_m, cfg.default_box_size_m)
        self.lay = frame_layout(spec, cfg)
        self.font = _font(cfg)
        self.base = self._base(np.asarray(static, dtype=bool))
        # Rays on a grid padded with obstacle, so off-map samples need no bounds test.
        self.labels = np.pad(np.asarray(static, dtype=np.int16), 1, constant_values=1)
        ang = 2.0 * np.pi * np.arange(cfg.lidar_rays) / cfg.lidar_rays
        self.dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        self.strips: dict[tuple[int, bool], np.ndarray] = {}
        self._title()

    def _base(self, static: np.ndarray) -> np.ndarray:
        lay, spec = self.lay, self.spec
        base = np.full((lay.height_px, lay.width_px), _INDEX["strip"], dtype=np.uint8)
        h, w = spec.shape
        cells_per_px = 1.0 / (lay.scale_px_per_m * spec.resolution_m)
        cols = np.minimum(((np.arange(lay.map_width_px) + 0.5) * cells_per_px).astype(int), w - 1)
        rows = np.minimum(((np.arange(lay.map_height_px) + 0.5) * cells_per_px).astype(int), h - 1)
        occ = static[h - 1 - rows[:, None], cols[None, :]]
        # Also every occupied cell's own pixel: walls thinner than a pixel stay drawn.
        r, c = np.nonzero(static)
        pu = np.minimum(((c + 0.5) / cells_per_px).astype(int), lay.map_width_px - 1)
        pv = (
            lay.map_height_px
            - 1
            - np.minimum(((r + 0.5) / cells_per_px).astype(int), lay.map_height_px - 1)
        )
        occ[pv, pu] = True
        sl = np.s_[: lay.map_height_px, lay.map_left_px : lay.map_left_px + lay.map_width_px]
        base[sl] = np.where(occ, _INDEX["static"], _INDEX["free"])
        return base

    def _cast(self, x: float, y: float, poses: dict[str, tuple[float, float, float]]):
        """Ray lengths [m] and whether each ray ends on a box, on static + box footprints."""
        labels = self.labels.copy()
        for name, pose in poses.items():
            foot = rasterize_rectangle(self.spec, pose[:2], self.tl.sizes[name], pose[2])
            labels[1:-1, 1:-1][foot] = 2
        res = self.spec.resolution_m
        u0 = (x - self.spec.origin_x_m) / res + 1.0
        v0 = (y - self.spec.origin_y_m) / res + 1.0
        ranges = np.empty(len(self.dirs))
        hit = np.empty(len(self.dirs), dtype=np.int16)
        _march(labels, u0, v0, self.dirs, 0.5, self.cfg.lidar_range_m / res, ranges, hit)
        ranges *= res
        return ranges, (hit == 2) & (ranges <= self.cfg.detection_range_m)

    def _strip(self, t: float, finished: bool) -> np.ndarray:
        shown = sum(_f(d.get("t_s", 0.0)) <= t + 1e-9 for d in self.tl.decisions)
        key = (shown, finished)
        if key not in self.strips:
            lay, cfg = self.lay, self.cfg
            rows = lay.height_px - lay.map_height_px - lay.line_px
            first = max(shown - cfg.caption_lines, 0)
            lines = [_caption(k + 1, self.tl.decisions[k]) for k in range(first, shown)]
            ink = Image.new("L", (lay.width_px, rows))
            draw = ImageDraw.Draw(ink)
            ramps = np.zeros(rows, dtype=np.uint8)
            for i, text in enumerate(lines):
                text = self._fit(text, lay.width_px - 12)
                draw.text((6, i * lay.line_px + 2), text, fill=255, font=self.font)
                top = i * lay.line_px
                newest = i == len(lines) - 1 and not finished
                ramps[top : top + lay.line_px] = _NEW_RAMP if newest else _TEXT_RAMP
            self.strips[key] = self._ink(np.asarray(ink), ramps[:, None])
        return self.strips[key]

    def _fit(self, text: str, width: int) -> str:
        if self.font.getlength(text) <= width:
            return text
        while text and self.font.getlength(text + "...") > width:
            text = text[:-1]
        return text + "..."

    @staticmethod
    def _ink(coverage: np.ndarray, ramp: np.ndarray | int) -> np.ndarray:
        level = (coverage.astype(np.uint16) * (_RAMP - 1) + 127) // 255
        return np.where(level > 0, ramp + level, _INDEX["strip"]).astype(np.uint8)

    def _status(self, t: float, finished: bool) -> str:
        rec = self.record
        clock = f"t = {t:5.1f} s"
        if not finished:
            return clock
        if rec.get("success"):
            return f"goal reached: total {_seconds(rec.get('total_s'))}   {clock}"
        return f"failed: {rec.get('failure_reason', '')}   {clock}"

    def _title(self) -> None:
        """Draw the constant left part of the header (scene, strategy, seed) into the base."""
        lay, rec = self.lay, self.record
        room = lay.width_px - 24 - self.font.getlength(self._status(self.tl.end_s, True))
        text = f"{rec.get('scene', '?')}, {rec.get('strategy', '?')}, seed {rec.get('seed', '?')}"
        ink = Image.new("L", (lay.width_px, lay.line_px))
        ImageDraw.Draw(ink).text((6, 2), self._fit(text, room), fill=255, font=self.font)
        row = self.lay.map_height_px
        self.base[row : row + lay.line_px] = self._ink(np.asarray(ink), _TEXT_RAMP)

    def _clock(self, out: np.ndarray, t: float, finished: bool) -> None:
        """The right part of the header: simulated time, and the outcome at the end."""
        text = self._fit(self._status(t, finished), self.lay.width_px - 12)
        width = math.ceil(self.font.getlength(text)) + 1
        ink = Image.new("L", (width, self.lay.line_px))
        ImageDraw.Draw(ink).text((0, 2), text, fill=255, font=self.font)
        row, right = self.lay.map_height_px, self.lay.width_px - 6
        out[row : row + self.lay.line_px, right - width : right] = self._ink(
            np.asarray(ink), _TEXT_RAMP
        )

    def frame(self, t: float) -> np.ndarray:
        """``(H, W) uint8`` palette indices of the frame at simulated time ``t`` [s]."""
        tl, lay, idx = self.tl, self.lay, _INDEX
        finished = t >= tl.end_s - 1e-9
        x, y = tl.robot_at(t)
        poses = {n: tl.box_at(n, t) for n in tl.boxes}
        out = self.base.copy()
        on_box = None
        if len(self.dirs):  # no rays: no fan (a still picture of the whole episode)
            ranges, on_box = self._cast(x, y, poses)
            ends = np.array([x, y]) + ranges[:, None] * self.dirs
            fan = Image.new("L", (lay.width_px, lay.map_height_px))
            ImageDraw.Draw(fan).polygon(lay.points(ends), fill=1)
            out[: lay.map_height_px][np.asarray(fan, dtype=bool)] |= _LIT
        self._clock(out, t, finished)
        out[lay.map_height_px + lay.line_px :] = self._strip(t, finished)
        img = Image.fromarray(out)
        draw = ImageDraw.Draw(img)
        path = tl.path_at(t)
        if len(path) > 1:
            # Only the part still ahead: from the path point nearest the robot on.
            k = int(np.argmin(np.hypot(path[:, 0] - x, path[:, 1] - y)))
            draw.line(lay.points(np.vstack([[x, y], path[k + 1 :]])), fill=idx["path"], width=2)
        traj = np.vstack([tl.robot_xy[tl.robot_t <= t], [x, y]])
        draw.line(lay.points(traj), fill=idx["trajectory"], width=2)
        for name, pose in poses.items():
            draw.polygon(
                lay.points(_corners(pose, tl.sizes[name])), fill=idx["box"], outline=idx["box_edge"]
            )
        if tl.people_t is not None and tl.people_xy is not None:
            # Tracks so far (the whole walk in a still picture), then each person now.
            seen = tl.people_xy[tl.people_t <= t]
            for a in range(tl.people_xy.shape[1]):
                if len(seen) > 1:
                    draw.line(lay.points(seen[:, a]), fill=idx["person_track"], width=1)
            rp = max(self.cfg.person_radius_m * lay.scale_px_per_m, 2.0)
            for pu, pv in np.column_stack(lay.to_px(*tl.people_at(t).T)):
                draw.ellipse((pu - rp, pv - rp, pu + rp, pv + rp), fill=idx["person"])
        if on_box is not None:
            for u, v in np.column_stack(lay.to_px(*ends[on_box].T)):
                draw.rectangle((u - 1, v - 1, u + 1, v + 1), fill=idx["hit"])
        self._markers(draw, t)
        u, v = lay.to_px(x, y)
        r = max(self.cfg.robot_radius_m * lay.scale_px_per_m, 2.0)
        draw.ellipse((u - r, v - r, u + r, v + r), fill=idx["robot"], outline=idx["robot_edge"])
        if tl.robot_yaw is not None:
            yaw = float(np.interp(t, tl.robot_t, tl.robot_yaw))
            tip = (u + r * math.cos(yaw), v - r * math.sin(yaw))
            draw.line((u, v, *tip), fill=idx["robot_edge"], width=2)
        return np.asarray(img)

    def _markers(self, draw: ImageDraw.ImageDraw, t: float) -> None:
        """Start (ring), goal (red square), chosen stock poses, dots where decisions were taken."""
        half = max(0.12 * self.lay.scale_px_per_m, 3.0)

        def box(xy: Sequence[float], r: float) -> tuple[float, float, float, float]:
            u, v = self.lay.to_px(*xy)
            return (u - r, v - r, u + r, v + r)

        rec = self.record
        if np.isfinite(rec.get("start_xy_m", math.nan)).all():
            draw.ellipse(box(rec["start_xy_m"], half), outline=_INDEX["start"], width=2)
        if np.isfinite(rec.get("goal_xy_m", math.nan)).all():
            draw.rectangle(box(rec["goal_xy_m"], half), fill=_INDEX["goal"])
        for d in self.tl.decisions:
            if _f(d.get("t_s", 0.0)) > t + 1e-9:
                break
            if d.get("stock_xy_m") is not None and d.get("action") == "remove":
                draw.rectangle(box(d["stock_xy_m"], half), outline=_INDEX["stock"], width=2)
            draw.ellipse(box(d["robot_xy_m"], 2.5), fill=_INDEX["decision"])


# ---------------------------------------------------------------------- writing


class _GifStream:
    """An animated GIF written frame by frame, each frame cropped to what changed.

    Pillow's own multi-frame writer keeps every frame until it closes; this one holds
    only the previous frame. An unchanged frame is written as one unchanged pixel, so
    the file has exactly one GIF frame per rendered frame.
    """

    def __init__(self, fp: BinaryIO) -> None:
        self.fp = fp
        self.prev: np.ndarray | None = None

    @staticmethod
    def _image(idx: np.ndarray) -> Image.Image:
        im = Image.fromarray(np.ascontiguousarray(idx))
        im.putpalette(PALETTE.tobytes())
        return im

    def add(self, idx: np.ndarray, duration_cs: int) -> None:
        """Append a frame shown for ``duration_cs`` centiseconds."""
        if self.prev is None:
            from PIL import GifImagePlugin

            header, _ = GifImagePlugin.getheader(self._image(idx), info={"loop": 0})
            self.fp.write(b"".join(header))
            r0, r1, c0, c1 = 0, idx.shape[0], 0, idx.shape[1]
        else:
            changed = idx != self.prev
            rows = np.flatnonzero(changed.any(axis=1))
            cols = np.flatnonzero(changed.any(axis=0))
            r0, r1, c0, c1 = (
                (0, 1, 0, 1) if rows.size == 0 else (rows[0], rows[-1] + 1, cols[0], cols[-1] + 1)
            )
        crop = self._image(idx[r0:r1, c0:c1])
        from PIL import GifImagePlugin

        data = GifImagePlugin.getdata(crop, (int(c0), int(r0)), duration=10 * max(duration_cs, 1))
        self.fp.write(b"".join(data))
        self.prev = idx

    def close(self) -> None:
        self.fp.write(b";")  # the GIF trailer


def mp4_unavailable_reason() -> str | None:
    """Why an MP4 cannot be written here (``None`` when it can): imageio-ffmpeg missing."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return "no MP4 encoder: install imageio-ffmpeg (pip install imageio-ffmpeg)"
    try:
        imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as exc:
        return f"no MP4 encoder: {exc}"
    return None


def render_frames(
    record: Mapping[str, Any],
    static: np.ndarray,
    spec: GridSpec,
    fps: int = 10,
    *,
    box_sizes_m: Mapping[str, Sequence[float]] | None = None,
    config: AnimationConfig | None = None,
    indexed: bool = False,
) -> Iterator[np.ndarray]:
    """The frames of :func:`animate_episode`, in memory, one at a time.

    Args:
        record: An episode record as a dict (fields: module docstring).
        static: ``(H, W) bool`` static occupancy of the scene.
        spec: Its grid.
        fps: Frames per second of video.
        box_sizes_m: ``{name: (size_x, size_y)}`` [m] of the boxes.
        config: Drawing options.
        indexed: Yield ``(H, W) uint8`` indices into :data:`PALETTE` instead of RGB.

    Yields:
        ``(H, W, 3) uint8`` RGB frames, all of the size :func:`frame_layout` gives.
    """
    cfg = config or AnimationConfig()
    renderer = _Renderer(record, static, spec, box_sizes_m, cfg)
    for t in frame_times(record, fps, cfg):
        idx = renderer.frame(float(t))
        yield idx if indexed else np.take(PALETTE, idx, axis=0)


def animate_episode(
    record: Mapping[str, Any],
    static: np.ndarray,
    spec: GridSpec,
    out_path: Path,
    fps: int = 10,
    *,
    box_sizes_m: Mapping[str, Sequence[float]] | None = None,
    config: AnimationConfig | None = None,
    formats: Sequence[str] = ("gif", "mp4"),
) -> list[Path]:
    """Write the animation of one recorded episode: one rendering pass, atomic files.

    The MP4 is skipped when no encoder is installed: :func:`mp4_unavailable_reason`
    says why (also logged), and the MP4 is missing from the result.

    Args:
        record: An episode record as a dict (fields: module docstring).
        static: ``(H, W) bool`` static occupancy of the scene.
        spec: Its grid.
        out_path: Where to write; its suffix is replaced by ``.gif`` and ``.mp4``.
        fps: Frames per second of video.
        box_sizes_m: ``{name: (size_x, size_y)}`` [m] of the boxes.
        config: Drawing options.
        formats: Which of ``gif``, ``mp4`` to write.

    Returns:
        The files written.

    Raises:
        ValueError: An unknown format.
    """
    unknown = sorted(set(formats) - {"gif", "mp4"})
    if unknown:
        raise ValueError(f"unknown animation format(s) {unknown} (known: gif, mp4)")
    targets = {f: Path(out_path).with_suffix(f".{f}") for f in ("gif", "mp4") if f in formats}
    if "mp4" in targets and (reason := mp4_unavailable_reason()) is not None:
        log.info("animation: MP4 skipped: %s", reason)
        del targets["mp4"]
    frames = render_frames(
        record, static, spec, fps, box_sizes_m=box_sizes_m, config=config, indexed=True
    )
    with contextlib.ExitStack() as stack:
        gif = mp4 = None
        if "gif" in targets:
            tmp = stack.enter_context(atomic_path(targets["gif"]))
            gif = _GifStream(stack.enter_context(open(tmp, "wb")))
        if "mp4" in targets:
            import imageio_ffmpeg  # optional: only when an encoder exists

            lay = frame_layout(spec, config)
            mp4 = imageio_ffmpeg.write_frames(
                str(stack.enter_context(atomic_path(targets["mp4"]))),
                (lay.width_px, lay.height_px),
                fps=fps,
                codec="libx264",
                pix_fmt_out="yuv420p",
                macro_block_size=16,
                ffmpeg_log_level="error",
                # The temporary file's suffix names no container.
                output_params=["-f", "mp4", "-preset", "veryfast"],
            )
            mp4.send(None)
            stack.callback(mp4.close)
        for k, idx in enumerate(frames):
            if gif is not None:
                # Centiseconds, rounded cumulatively so that the total duration is exact.
                gif.add(idx, round((k + 1) * 100 / fps) - round(k * 100 / fps))
            if mp4 is not None:
                mp4.send(np.take(PALETTE, idx, axis=0).tobytes())
        if gif is not None:
            gif.close()
    return list(targets.values())


def save_final_frame(
    record: Mapping[str, Any],
    static: np.ndarray,
    spec: GridSpec,
    out_path: Path,
    *,
    box_sizes_m: Mapping[str, Sequence[float]] | None = None,
    config: AnimationConfig | None = None,
) -> Path:
    """Write the episode's last frame as a PNG (atomic): the trail from the start, the
    boxes where they ended, every decision as a caption. What ``namo run`` draws: a
    picture in milliseconds, without matplotlib's start-up (the report's Fig. 7 panels
    are matplotlib's)."""
    cfg = config or AnimationConfig()
    renderer = _Renderer(record, static, spec, box_sizes_m, cfg)
    end = float(frame_times(record, 10, cfg)[-1])
    rgb = np.take(PALETTE, renderer.frame(end), axis=0)
    with atomic_path(Path(out_path)) as tmp:
        Image.fromarray(rgb).save(tmp, format="PNG")
    return Path(out_path)
