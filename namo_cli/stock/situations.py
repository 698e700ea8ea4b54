"""Stock-region situations drawn from scenes, and a seeded bank of them (IV-A.2).

"At each episode, an instance is created by planning from a random start point to a
random goal in a randomly chosen environment." One situation here:

1. a random start and goal: in the scene's start and goal regions, or, on procedural
   maps (``anywhere``), any two free cells at least ``stock.min_start_goal_m`` apart;
2. the A* path between them on the static map inflated by the robot radius;
3. a movable box on the path, at a random arc length, not overlapping a wall (the
   scene's own box size and yaw when ``use_scene_box``, else random in
   ``maps.procedural``'s size range);
4. the robot pose at detection: the first path cell from which a lidar ray hits the box
   within ``sensing.detection_range_m``;
5. the visibility from that pose (the box blocks rays and casts its shadow, its own
   footprint counts as clear) and the remaining path dilated by the robot radius.

Building one costs ~10 ms (A*, ray casting, a distance transform), far more than an
environment step, so training draws from a :class:`SituationBank` built once, seeded.
The bank keeps each situation's two boolean maps bit-packed and one social cost map per
scene, ~20 KB a situation on an 8 x 6 m map.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_closing

from namo_cli.geometry.astar import shortest_path
from namo_cli.geometry.grid import GridSpec, rasterize_rectangle
from namo_cli.geometry.inflate import inflate
from namo_cli.geometry.pathmap import dilated_path
from namo_cli.geometry.social import social_cost_map
from namo_cli.geometry.visibility import grid_lidar_ranges, ray_angles, visibility_map
from namo_cli.params import Params
from namo_cli.scenes.raster import rasterize_scene
from namo_cli.scenes.scenarios import box_index_on_path
from namo_cli.scenes.scene import Scene
from namo_cli.stock.situation import StockSituation

#: Attempts at drawing start, goal and box before a scene is given up for this draw.
_ATTEMPTS = 30


@dataclass(frozen=True, eq=False)
class SceneContext:
    """A scene prepared once for drawing many situations.

    Attributes:
        name: Scene name.
        spec: Its grid.
        static: ``(H, W) bool`` static obstacles.
        free: ``(H, W) bool`` where the robot's centre may be (inflated map's complement).
        social: ``(H, W) float`` social cost in [0, 1] (eq. 2-3).
        start_cells: ``(N, 2) int`` candidate start cells.
        goal_cells: ``(M, 2) int`` candidate goal cells.
        anywhere: Start and goal drawn from all free cells (a minimum distance apart).
        box_size_m: The box sides [m] to use, or ``None`` to draw them.
        box_yaw_rad: The box yaw [rad] to use, or ``None`` to draw it.
    """

    name: str
    spec: GridSpec
    static: np.ndarray
    free: np.ndarray
    social: np.ndarray
    start_cells: np.ndarray
    goal_cells: np.ndarray
    anywhere: bool
    box_size_m: tuple[float, float] | None
    box_yaw_rad: float | None


def scene_context(
    scene: Scene, params: Params, anywhere: bool = False, use_scene_box: bool = False
) -> SceneContext:
    """Rasterise ``scene`` and compute what every situation on it shares.

    Args:
        scene: The scene (its movable boxes are ignored: one box is placed per situation).
        params: Grid, robot, social and stock parameters.
        anywhere: Draw start and goal from all free cells instead of the regions.
        use_scene_box: Give the placed box the size and yaw of the scene's first box.

    Returns:
        The context.
    """
    res = params.grid.resolution_m
    grid = rasterize_scene(scene, res)
    free = ~inflate(grid.static, params.robot.radius_m, res)
    all_free = np.argwhere(free)
    if anywhere:
        starts = goals = all_free
    else:
        starts = np.argwhere(free & grid.start_region)
        goals = np.argwhere(free & grid.goal_region)
    box_size, box_yaw = None, None
    if use_scene_box and scene.boxes:
        b = scene.boxes[0]
        box_size, box_yaw = (b.size_x_m, b.size_y_m), b.yaw_rad
    return SceneContext(
        name=scene.name,
        spec=grid.spec,
        static=grid.static,
        free=free,
        social=social_cost_map(grid.static, res, params.social),
        start_cells=starts,
        goal_cells=goals,
        anywhere=anywhere,
        box_size_m=box_size,
        box_yaw_rad=box_yaw,
    )


def _detection_index(
    ctx: SceneContext, cells: np.ndarray, box: np.ndarray, params: Params
) -> int | None:
    """First path index from which a lidar ray hits the box within detection range."""
    spec = ctx.spec
    res = spec.resolution_m
    detect_m = params.sensing.detection_range_m
    box_cells = np.argwhere(box)
    # Distance from each path cell to the nearest box cell, in metres.
    near = np.full(len(cells), np.inf)
    for lo in range(0, len(cells), 256):
        d = cells[lo : lo + 256, None, :] - box_cells[None, :, :]
        near[lo : lo + 256] = np.sqrt((d**2).sum(axis=2).min(axis=1)) * res
    blocking = ctx.static | box
    angles = ray_angles(params.sensing.lidar_rays)
    # A ray ending inside the box's cell-dilated footprint has hit it.
    hit_zone = box.copy()
    hit_zone[1:, :] |= box[:-1, :]
    hit_zone[:-1, :] |= box[1:, :]
    hit_zone[:, 1:] |= box[:, :-1]
    hit_zone[:, :-1] |= box[:, 1:]
    clear_of_box = near > params.robot.radius_m + 0.05
    for k in np.flatnonzero((near <= detect_m) & clear_of_box):
        x, y = spec.cell_to_world(*cells[k])
        ranges = grid_lidar_ranges(blocking, spec, x, y, len(angles), detect_m + res)
        ends_x = x + np.minimum(ranges, detect_m) * np.cos(angles)
        ends_y = y + np.minimum(ranges, detect_m) * np.sin(angles)
        cols = np.floor((ends_x + 0.5 * res * np.cos(angles) - spec.origin_x_m) / res)
        rows = np.floor((ends_y + 0.5 * res * np.sin(angles) - spec.origin_y_m) / res)
        ok = (rows >= 0) & (rows < spec.shape[0]) & (cols >= 0) & (cols < spec.shape[1])
        ok &= ranges <= detect_m
        if hit_zone[rows[ok].astype(int), cols[ok].astype(int)].any():
            return int(k)
    return None


def seen_free_space(
    static: np.ndarray,
    box: np.ndarray,
    spec: GridSpec,
    robot_xy_m: tuple[float, float],
    params: Params,
) -> np.ndarray:
    """``M_visi`` before cropping: :func:`visibility_map`, its one-cell notches closed.

    The lidar polygon's chords between rays that hit a rotated box's staircase outline
    cut off single free cells in front of its visible faces. Such a cell, unseen only on
    the grid, makes every move of the candidate a refused one (measured on 60 situations
    of the training cases: 51 had no clear first move, 16 after the closing, those in
    real shadows; a valid pose within 30 moves of 2 px rose from 17 % to 69 % of them,
    boxes then anywhere on the path). A 3x3 closing of the seen set, kept to free cells,
    fills them and moves a shadow's staircase edge by at most one cell.

    Args:
        static: ``(H, W) bool`` static obstacles.
        box: ``(H, W) bool`` the box's footprint (blocks rays, counts as clear).
        spec: The grid.
        robot_xy_m: Sensor position [m].
        params: Lidar rays and range.

    Returns:
        ``(H, W) bool``, True = seen free space or the box's own footprint.
    """
    seen = visibility_map(
        static,
        box,
        box,
        spec,
        robot_xy_m[0],
        robot_xy_m[1],
        params.sensing.lidar_rays,
        params.sensing.lidar_range_m,
    )
    closed = binary_closing(seen, structure=np.ones((3, 3), dtype=bool), border_value=0)
    return seen | (closed & ~static & ~box)


def sample_situation(
    ctx: SceneContext, rng: np.random.Generator, params: Params
) -> StockSituation | None:
    """Draw one situation on a scene (see the module docstring for the recipe).

    Args:
        ctx: The prepared scene.
        rng: The generator every random choice comes from.
        params: Robot, sensing, stock and procedural (box size) parameters.

    Returns:
        The situation, or ``None`` when ``_ATTEMPTS`` draws found no usable one.
    """
    spec = ctx.spec
    res = spec.resolution_m
    if len(ctx.start_cells) == 0 or len(ctx.goal_cells) == 0:
        return None
    proc = params.maps.procedural
    min_sep_px = params.stock.min_start_goal_m / res
    for _ in range(_ATTEMPTS):
        start = ctx.start_cells[rng.integers(len(ctx.start_cells))]
        goal = ctx.goal_cells[rng.integers(len(ctx.goal_cells))]
        if ctx.anywhere and np.hypot(*(start - goal)) < min_sep_px:
            continue
        path = shortest_path(ctx.free, tuple(start), tuple(goal), res)
        if path is None:
            continue
        if ctx.box_size_m is None:
            size = tuple(rng.uniform(proc.box_size_min_m, proc.box_size_max_m, size=2))
        else:
            size = ctx.box_size_m
        yaw = float(rng.uniform(0.0, np.pi / 2)) if ctx.box_yaw_rad is None else ctx.box_yaw_rad
        half_diag = float(np.hypot(*size)) / 2.0
        # The robot meets the box while navigating, at about the detection range (IV-A.1);
        # the box leaves the goal reachable.
        k_box = box_index_on_path(
            path.cells,
            res,
            params.sensing.detection_range_m + half_diag,
            params.robot.radius_m + half_diag + 0.1,
            rng,
        )
        if k_box is None:
            continue
        bx, by = spec.cell_to_world(*path.cells[k_box])
        box = rasterize_rectangle(spec, (bx, by), size, yaw)
        if (box & ctx.static).any() or not box.any():
            continue
        k_robot = _detection_index(ctx, path.cells[:k_box], box, params)
        if k_robot is None:
            continue
        rx, ry = spec.cell_to_world(*path.cells[k_robot])
        visible = seen_free_space(ctx.static, box, spec, (rx, ry), params)
        return StockSituation(
            spec=spec,
            visible=visible,
            path_dilated=dilated_path(spec, path.cells[k_robot:], params.robot.radius_m),
            box_pose=(bx, by, yaw),
            box_size_m=(float(size[0]), float(size[1])),
            social_cost=ctx.social,
            robot_xy_m=(rx, ry),
        )
    return None


@dataclass(frozen=True, eq=False)
class SituationBank:
    """Many situations, compactly: bit-packed maps, one social cost map per scene.

    Attributes:
        scene_names: Names of the scenes the situations come from.
        specs: Grid of each scene.
        social: ``(H, W) float16`` social cost map of each scene.
        scene_index: ``(n,) int`` scene of each situation.
        visible_bits: ``(n,)`` packed ``visible`` maps (``np.packbits`` of the raveled grid).
        path_bits: ``(n,)`` packed ``path_dilated`` maps.
        box_pose: ``(n, 3)`` box ``x [m], y [m], yaw [rad]``.
        box_size_m: ``(n, 2)`` box sides [m].
        robot_xy_m: ``(n, 2)`` robot position at detection [m].
    """

    scene_names: tuple[str, ...]
    specs: tuple[GridSpec, ...]
    social: tuple[np.ndarray, ...]
    scene_index: np.ndarray
    visible_bits: tuple[np.ndarray, ...]
    path_bits: tuple[np.ndarray, ...]
    box_pose: np.ndarray
    box_size_m: np.ndarray
    robot_xy_m: np.ndarray

    def __len__(self) -> int:
        return int(self.scene_index.shape[0])

    def scene_of(self, k: int) -> str:
        """Name of the scene situation ``k`` was drawn on."""
        return self.scene_names[int(self.scene_index[k])]

    def situation(self, k: int) -> StockSituation:
        """Situation ``k``, unpacked."""
        s = int(self.scene_index[k])
        spec = self.specs[s]
        n_cells = spec.shape[0] * spec.shape[1]

        def unpack(bits: np.ndarray) -> np.ndarray:
            return np.unpackbits(bits, count=n_cells).reshape(spec.shape).astype(bool)

        x, y, yaw = (float(v) for v in self.box_pose[k])
        return StockSituation(
            spec=spec,
            visible=unpack(self.visible_bits[k]),
            path_dilated=unpack(self.path_bits[k]),
            box_pose=(x, y, yaw),
            box_size_m=(float(self.box_size_m[k, 0]), float(self.box_size_m[k, 1])),
            social_cost=self.social[s],
            robot_xy_m=(float(self.robot_xy_m[k, 0]), float(self.robot_xy_m[k, 1])),
        )


def bank_from_situations(
    situations: Sequence[StockSituation], names: Sequence[str] | None = None
) -> SituationBank:
    """A bank holding the given situations, one scene entry each.

    Args:
        situations: Situations (e.g. hand-made ones, or detections from a simulation).
        names: Scene name of each (``situation_<k>`` by default).
    """
    names = list(names) if names is not None else [f"situation_{k}" for k in range(len(situations))]
    return SituationBank(
        scene_names=tuple(names),
        specs=tuple(s.spec for s in situations),
        social=tuple(np.asarray(s.social_cost, dtype=np.float16) for s in situations),
        scene_index=np.arange(len(situations), dtype=np.int32),
        visible_bits=tuple(
            np.packbits(np.asarray(s.visible, dtype=bool).ravel()) for s in situations
        ),
        path_bits=tuple(
            np.packbits(np.asarray(s.path_dilated, dtype=bool).ravel()) for s in situations
        ),
        box_pose=np.asarray([s.box_pose for s in situations], dtype=float).reshape(-1, 3),
        box_size_m=np.asarray([s.box_size_m for s in situations], dtype=float).reshape(-1, 2),
        robot_xy_m=np.asarray([s.robot_xy_m for s in situations], dtype=float).reshape(-1, 2),
    )


def build_bank(
    contexts: Sequence[SceneContext],
    n: int,
    rng: np.random.Generator,
    params: Params,
    weights: Sequence[float] | None = None,
    advance: Callable[[int], None] | None = None,
) -> SituationBank:
    """Draw ``n`` situations, each on a scene chosen at random.

    Args:
        contexts: The prepared scenes.
        n: Number of situations.
        rng: The generator (same seed, same bank).
        params: As for :func:`sample_situation`.
        weights: Relative probability of drawing each scene (uniform when ``None``).
        advance: Called with 1 after each situation (a progress bar).

    Returns:
        The bank.

    Raises:
        ValueError: No scene yields a situation.
    """
    if not contexts:
        raise ValueError("no scenes to draw situations from")
    p = np.ones(len(contexts)) if weights is None else np.asarray(weights, dtype=float)
    p = p / p.sum()
    index, vis, path, pose, size, robot = [], [], [], [], [], []
    failures = 0
    while len(index) < n:
        s = int(rng.choice(len(contexts), p=p))
        sit = sample_situation(contexts[s], rng, params)
        if sit is None:
            failures += 1
            if failures > 20 * (len(index) + 10):
                raise ValueError("the scenes yield almost no stock situations")
            continue
        index.append(s)
        vis.append(np.packbits(sit.visible.ravel()))
        path.append(np.packbits(sit.path_dilated.ravel()))
        pose.append(sit.box_pose)
        size.append(sit.box_size_m)
        robot.append(sit.robot_xy_m)
        if advance is not None:
            advance(1)
    return SituationBank(
        scene_names=tuple(c.name for c in contexts),
        specs=tuple(c.spec for c in contexts),
        social=tuple(c.social.astype(np.float16) for c in contexts),
        scene_index=np.asarray(index, dtype=np.int32),
        visible_bits=tuple(vis),
        path_bits=tuple(path),
        box_pose=np.asarray(pose, dtype=float).reshape(-1, 3),
        box_size_m=np.asarray(size, dtype=float).reshape(-1, 2),
        robot_xy_m=np.asarray(robot, dtype=float).reshape(-1, 2),
    )


#: Fig. 5's four training cases.
TRAINING_SCENES: tuple[str, ...] = ("train_1", "train_2", "train_3", "train_4")


def named_contexts(
    names: Sequence[str], params: Params, use_scene_box: bool = False
) -> list[SceneContext]:
    """Contexts of shipped scenes (start and goal in their regions)."""
    from namo_cli.scenes.registry import resolve_scene

    return [scene_context(resolve_scene(n), params, use_scene_box=use_scene_box) for n in names]


def procedural_contexts(
    rng: np.random.Generator, count: int, params: Params, prefix: str
) -> list[SceneContext]:
    """Contexts of ``count`` procedural maps (start and goal anywhere on them)."""
    from namo_cli.scenes.procedural import generate_scene

    return [
        scene_context(
            generate_scene(rng, params.maps.procedural, f"{prefix}_{i:03d}"), params, anywhere=True
        )
        for i in range(count)
    ]


def mixed_weights(n_named: int, n_procedural: int, named_share: float) -> list[float]:
    """Per-scene draw weights giving the named scenes ``named_share`` of the situations."""
    if n_procedural == 0:
        return [1.0] * n_named
    if n_named == 0:
        return [1.0] * n_procedural
    return [named_share / n_named] * n_named + [(1.0 - named_share) / n_procedural] * n_procedural


def demo_bank(n: int = 16, seed: int = 0) -> SituationBank:
    """A small bank on Fig. 5's four training cases, with default parameters.

    What ``gymnasium.make("namo/StockRegion-v0")`` draws from when given no bank.
    """
    params = Params()
    contexts = named_contexts(TRAINING_SCENES, params)
    return build_bank(contexts, n, np.random.default_rng(seed), params)
