"""Seeded random indoor layouts: rooms off a corridor, doors, furniture, boxes on the path.

Beyond the paper's fixed environments, training and held-out tests need many layouts.
A layout is drawn in a frame ``(u, v)`` where ``u`` runs along a corridor of random
width and ``v`` across it (the frame is the world's, or its transpose for a vertical
corridor):

* the corridor spans the whole length; on each side with room enough, a row of rooms
  (or two rows when the side is deep: back rooms open onto the room in front of them);
* every front room has a door onto the corridor; with some probability neighbouring
  rooms share a door too, which makes loops, hence detours;
* up to ``clutter_max`` furniture blocks stand against room walls, clear of doors;
* the start and goal regions lie in two different rooms, far apart when possible;
* ``boxes`` movable boxes stand on the static shortest path between the region centres,
  out of doorways and regions, each seen at least 1 m ahead and with a stock pose in
  reach (so the scene is solvable by removal).

A draw that fails a check is thrown away and redrawn (bounded). The same generator
state gives the same scene: all randomness comes from the ``rng`` passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.ndimage import distance_transform_edt

from namo_cli.errors import SceneError
from namo_cli.geometry.inflate import inflate
from namo_cli.params import ProceduralParams
from namo_cli.scenes.properties import (
    arc_lengths_m,
    contact_index,
    plan,
    region_cell,
    sight_m,
    stock_distance_m,
    swept_mask,
)
from namo_cli.scenes.raster import box_mask, rasterize_scene, validate_scene
from namo_cli.scenes.scene import MovableBox, Rect, Scene

MIN_ROOM_M = 1.6  # smallest room side [m]
DOOR_MARGIN_M = 0.15  # wall left either side of a door [m]
DOOR_CLEAR_M = 0.6  # no furniture, box or region within this of a door opening [m]
EXTRA_DOOR_P = 0.35  # chance that two neighbouring rooms share a door
MIN_SIGHT_M = 1.0  # a box must be visible this far ahead on the path [m]
MAX_ATTEMPTS = 60


@dataclass
class _Room:
    """A room's interior ``[u0, u1] x [v0, v1]`` in the layout frame [m]."""

    u0: float
    v0: float
    u1: float
    v1: float

    @property
    def centre(self) -> tuple[float, float]:
        return ((self.u0 + self.u1) / 2.0, (self.v0 + self.v1) / 2.0)


@dataclass
class _Layout:
    """Rectangles in the layout frame: walls, furniture, door openings, rooms."""

    walls: list[tuple[float, float, float, float]] = field(default_factory=list)
    furniture: list[tuple[float, float, float, float]] = field(default_factory=list)
    doors: list[tuple[float, float, float, float]] = field(default_factory=list)
    rooms: list[_Room] = field(default_factory=list)


def _split(rng: np.random.Generator, a0: float, a1: float, t: float, lo: float) -> list[float]:
    """Cut ``[a0, a1]`` into pieces >= ``lo`` separated by walls of thickness ``t``.

    Returns the boundaries ``[a0, w1, w1 + t, w2, w2 + t, ..., a1]`` as a flat list of
    piece ends (pairs).
    """
    cuts = [a0]
    pos = a0
    while a1 - pos > 2 * lo + t:
        width = float(rng.uniform(lo, min(2.2 * lo, a1 - pos - lo - t)))
        pos += width
        cuts += [pos, pos + t]
        pos += t
    cuts.append(a1)
    return cuts


def _wall_with_doors(
    lay: _Layout,
    along_u: bool,
    fixed0: float,
    t: float,
    a0: float,
    a1: float,
    doors: list[tuple[float, float]],
) -> None:
    """A wall of thickness ``t`` from ``a0`` to ``a1`` (along u or v), minus door gaps."""
    pos = a0
    for d0, d1 in sorted(doors):
        if d0 > pos:
            lay.walls.append(
                (pos, fixed0, d0, fixed0 + t) if along_u else (fixed0, pos, fixed0 + t, d0)
            )
        lay.doors.append((d0, fixed0, d1, fixed0 + t) if along_u else (fixed0, d0, fixed0 + t, d1))
        pos = d1
    if pos < a1:
        lay.walls.append(
            (pos, fixed0, a1, fixed0 + t) if along_u else (fixed0, pos, fixed0 + t, a1)
        )


def _door_at(rng: np.random.Generator, a0: float, a1: float, width: float) -> tuple[float, float]:
    lo, hi = a0 + DOOR_MARGIN_M, a1 - DOOR_MARGIN_M - width
    start = float(rng.uniform(lo, hi)) if hi > lo else (a0 + a1 - width) / 2.0
    return (start, start + width)


def _room_row(
    rng: np.random.Generator,
    lay: _Layout,
    length: float,
    v0: float,
    v1: float,
    t: float,
    door_w: float,
    min_room: float,
) -> list[_Room]:
    """Rooms side by side over ``u in [0, length]``, ``v in [v0, v1]``; partitions with
    optional shared doors. Returns the rooms, in u order."""
    cuts = _split(rng, 0.0, length, t, min_room)
    rooms = [_Room(cuts[i], v0, cuts[i + 1], v1) for i in range(0, len(cuts), 2)]
    for left in rooms[:-1]:
        doors = []
        if rng.random() < EXTRA_DOOR_P and v1 - v0 > door_w + 2 * DOOR_MARGIN_M:
            doors.append(_door_at(rng, v0, v1, door_w))
        _wall_with_doors(lay, False, left.u1, t, v0, v1, doors)
    return rooms


def _row_depths(rng: np.random.Generator, depth: float, t: float, min_room: float) -> list[float]:
    """Depths [m] of the rows of rooms filling ``depth``: about 2.2-3.8 m each."""
    most = max(int((depth + t) // (min_room + t)), 1)
    rows = min(max(round(depth / float(rng.uniform(2.2, 3.8))), 1), most)
    usable = depth - (rows - 1) * t
    weights = rng.uniform(0.8, 1.2, rows)
    depths = usable * weights / weights.sum()
    # Pull any row under the minimum up, taking from the deepest.
    while depths.min() < min_room and rows > 1:
        depths[np.argmax(depths)] -= min_room - depths.min()
        depths[np.argmin(depths)] = min_room
    return [float(d) for d in depths]


def _side(
    rng: np.random.Generator,
    lay: _Layout,
    p: ProceduralParams,
    length: float,
    v_wall: float,
    v_far: float,
    door_w: float,
    min_room: float,
) -> None:
    """Rows of rooms between the corridor's face ``v_wall`` and the outer wall ``v_far``.

    The corridor wall (thickness ``p.wall_thickness_m``) is added here with one door per
    room of the first row; each room of a further row opens onto the room in front of
    it that it overlaps most.
    """
    t = p.wall_thickness_m
    sign = 1.0 if v_far > v_wall else -1.0
    near = v_wall + sign * t  # the rooms' face of the corridor wall
    front: list[_Room] = []
    wall_face = v_wall  # corridor-side face of the wall before the current row
    for depth in _row_depths(rng, abs(v_far - near), t, min_room):
        row_v = sorted((wall_face + sign * t, wall_face + sign * (t + depth)))
        rooms = _room_row(rng, lay, length, row_v[0], row_v[1], t, door_w, min_room)
        doors = []
        for room in rooms:
            if not front:
                doors.append(_door_at(rng, room.u0, room.u1, door_w))
                continue
            best = max(front, key=lambda f, r=room: min(f.u1, r.u1) - max(f.u0, r.u0))
            doors.append(_door_at(rng, max(best.u0, room.u0), min(best.u1, room.u1), door_w))
        _wall_with_doors(lay, True, min(wall_face, wall_face + sign * t), t, 0.0, length, doors)
        lay.rooms += rooms
        front = rooms
        wall_face = wall_face + sign * (t + depth)


def _furnish(rng: np.random.Generator, lay: _Layout, count: int) -> None:
    """Up to ``count`` furniture blocks against room walls, clear of doors."""
    for _ in range(count):
        for _try in range(20):
            room = lay.rooms[int(rng.integers(len(lay.rooms)))]
            along = float(rng.uniform(0.5, 1.3))
            deep = float(rng.uniform(0.4, 0.8))
            side = int(rng.integers(4))
            w, h = room.u1 - room.u0, room.v1 - room.v0
            if side < 2:  # against the v0 or v1 wall
                if along > w - 0.2 or deep > h / 2.5:
                    continue
                u0 = float(rng.uniform(room.u0, room.u1 - along))
                v0 = room.v0 if side == 0 else room.v1 - deep
                rect = (u0, v0, u0 + along, v0 + deep)
            else:  # against the u0 or u1 wall
                if along > h - 0.2 or deep > w / 2.5:
                    continue
                v0 = float(rng.uniform(room.v0, room.v1 - along))
                u0 = room.u0 if side == 2 else room.u1 - deep
                rect = (u0, v0, u0 + deep, v0 + along)
            if any(_overlap(rect, d, DOOR_CLEAR_M) for d in lay.doors):
                continue
            if any(_overlap(rect, f, 0.1) for f in lay.furniture):
                continue
            lay.furniture.append(rect)
            break


def _overlap(a: tuple[float, ...], b: tuple[float, ...], margin: float) -> bool:
    return not (
        a[2] + margin <= b[0]
        or b[2] + margin <= a[0]
        or a[3] + margin <= b[1]
        or b[3] + margin <= a[1]
    )


def _region_in(
    rng: np.random.Generator, room: _Room, lay: _Layout
) -> tuple[float, float, float, float] | None:
    """A square region of 0.6-1.0 m inside ``room``, clear of furniture and doors."""
    for _ in range(20):
        side = min(float(rng.uniform(0.6, 1.0)), room.u1 - room.u0 - 0.61, room.v1 - room.v0 - 0.61)
        if side < 0.4:
            return None
        u0 = float(rng.uniform(room.u0 + 0.3, room.u1 - 0.3 - side))
        v0 = float(rng.uniform(room.v0 + 0.3, room.v1 - 0.3 - side))
        rect = (u0, v0, u0 + side, v0 + side)
        if any(_overlap(rect, f, 0.3) for f in lay.furniture):
            continue
        if any(_overlap(rect, d, 0.2) for d in lay.doors):
            continue
        return rect
    return None


def _draw_layout(rng: np.random.Generator, p: ProceduralParams) -> tuple[_Layout, bool]:
    """One random layout in its own frame; returns it and whether u is the world's y."""
    along_x = p.width_m >= p.height_m
    if rng.random() < 0.25:
        along_x = not along_x
    length, depth = (p.width_m, p.height_m) if along_x else (p.height_m, p.width_m)
    t = p.wall_thickness_m
    cw = float(rng.uniform(p.corridor_width_min_m, p.corridor_width_max_m))
    door_w = p.door_width_m
    min_room = max(MIN_ROOM_M, door_w + 2 * DOOR_MARGIN_M + 0.2)
    lay = _Layout()
    side_min = min_room + t
    if depth >= cw + 2 * side_min:
        c0 = float(rng.uniform(side_min, depth - cw - side_min))
        _side(rng, lay, p, length, c0, 0.0, door_w, min_room)
        _side(rng, lay, p, length, c0 + cw, depth, door_w, min_room)
        corridor = _Room(0.0, c0, length, c0 + cw)
    elif depth >= cw + side_min:
        # Room for one side only: the corridor runs along an outer wall.
        if rng.random() < 0.5:
            _side(rng, lay, p, length, cw, depth, door_w, min_room)
            corridor = _Room(0.0, 0.0, length, cw)
        else:
            _side(rng, lay, p, length, depth - cw, 0.0, door_w, min_room)
            corridor = _Room(0.0, depth - cw, length, depth)
    else:
        # Too shallow for a corridor: an enfilade of rooms, each opening onto the next.
        cuts = _split(rng, 0.0, length, t, min_room)
        lay.rooms = [_Room(cuts[i], 0.0, cuts[i + 1], depth) for i in range(0, len(cuts), 2)]
        for left in lay.rooms[:-1]:
            _wall_with_doors(
                lay, False, left.u1, t, 0.0, depth, [_door_at(rng, 0.0, depth, door_w)]
            )
        corridor = None
    if corridor is not None and len(lay.rooms) < 2:
        lay.rooms.append(corridor)
    _furnish(rng, lay, int(rng.integers(0, p.clutter_max + 1)))
    return lay, not along_x


def _to_world(rect: tuple[float, ...], transpose: bool) -> Rect:
    # "+ 0.0" turns a rounded -0.0 into 0.0 (same cells; a cleaner scene file).
    u0, v0, u1, v1 = (round(float(v), 3) + 0.0 for v in rect)
    return Rect(v0, u0, v1, u1) if transpose else Rect(u0, v0, u1, v1)


def _pick_rooms(rng: np.random.Generator, rooms: list[_Room]) -> tuple[_Room, _Room]:
    """Two different rooms, drawn among the pairs at least half the largest distance apart."""
    pairs = [(a, b) for i, a in enumerate(rooms) for b in rooms[i + 1 :]]
    dist = np.array([math.dist(a.centre, b.centre) for a, b in pairs])
    far = np.nonzero(dist >= 0.5 * dist.max())[0]
    a, b = pairs[int(far[rng.integers(len(far))])]
    return (a, b) if rng.random() < 0.5 else (b, a)


def _place_boxes(
    rng: np.random.Generator,
    scene: Scene,
    p: ProceduralParams,
    door_rects: list[Rect],
    robot_radius_m: float,
    resolution_m: float,
) -> tuple[MovableBox, ...] | None:
    """``p.boxes`` boxes on the static shortest path, or None when they do not fit."""
    grid = rasterize_scene(scene, resolution_m)
    spec = grid.spec
    free = ~inflate(grid.static, robot_radius_m, resolution_m)
    start = region_cell(spec, scene.start_region, free)
    goal = region_cell(spec, scene.goal_region, free)
    path = plan(grid.static, None, start, goal, robot_radius_m, resolution_m)
    if path is None:
        return None
    swept = swept_mask(spec.shape, path, robot_radius_m, resolution_m)
    arcs = arc_lengths_m(path, resolution_m)
    pts = spec.cells_to_world(path.cells)
    keep_out = [*door_rects, scene.start_region, scene.goal_region]
    ok = np.ones(len(pts), dtype=bool)
    for r in keep_out:
        ok &= ~(
            (pts[:, 0] > r.x_min - DOOR_CLEAR_M)
            & (pts[:, 0] < r.x_max + DOOR_CLEAR_M)
            & (pts[:, 1] > r.y_min - DOOR_CLEAR_M)
            & (pts[:, 1] < r.y_max + DOOR_CLEAR_M)
        )
    ok &= arcs > 1.5  # seen from the path before it is reached
    placed: list[tuple[float, MovableBox]] = []
    masks = np.zeros(spec.shape, dtype=bool)
    near_boxes = np.zeros(spec.shape, dtype=bool)
    for _ in range(p.boxes):
        found = None
        for idx in rng.permutation(np.nonzero(ok)[0])[:40]:
            if any(abs(arcs[idx] - a) < 1.5 for a, _b in placed):
                continue
            step = pts[min(idx + 4, len(pts) - 1)] - pts[max(idx - 4, 0)]
            heading = math.atan2(step[1], step[0])
            offset = float(rng.uniform(-0.1, 0.1))  # off the path's centre line, still on it
            box = MovableBox(
                name="box",
                x_m=round(float(pts[idx, 0] - offset * math.sin(heading)), 3),
                y_m=round(float(pts[idx, 1] + offset * math.cos(heading)), 3),
                size_x_m=round(float(rng.uniform(p.box_size_min_m, p.box_size_max_m)), 3),
                size_y_m=round(float(rng.uniform(p.box_size_min_m, p.box_size_max_m)), 3),
                yaw_rad=round(heading + float(rng.uniform(-0.2, 0.2)), 3),
            )
            mask = box_mask(spec, box)
            if (mask & (grid.static | near_boxes)).any():
                continue
            contact = contact_index(path, mask, robot_radius_m, resolution_m)
            if contact is None:
                continue
            if sight_m(grid.static, mask, path, contact, arcs, resolution_m, 2.0) < MIN_SIGHT_M:
                continue
            side = max(box.size_x_m, box.size_y_m)
            if not math.isfinite(
                stock_distance_m(grid.static, mask, masks, swept, side, resolution_m)
            ):
                continue
            found = (float(arcs[idx]), box, mask)
            break
        if found is None:
            return None
        placed.append(found[:2])
        masks |= found[2]
        near_boxes = distance_transform_edt(~masks) * resolution_m <= 0.1
    # Scene order is the order the robot meets them.
    placed.sort(key=lambda item: item[0])
    return tuple(replace(b, name=f"box{i + 1}") for i, (_a, b) in enumerate(placed))


def generate_scene(
    rng: np.random.Generator,
    params: ProceduralParams,
    name: str,
    robot_radius_m: float = 0.25,
    resolution_m: float = 0.025,
) -> Scene:
    """A random valid indoor scene.

    Args:
        rng: The only source of randomness; the same state gives the same scene.
        params: Layout parameters (size, corridor and door widths, clutter, boxes).
        name: The scene's name.
        robot_radius_m: Robot radius [m] the scene is validated for.
        resolution_m: Grid resolution [m/px] the scene is validated at.

    Returns:
        A scene of kind ``procedural`` that passes ``validate_scene`` with every box on
        the static shortest path between the region centres.

    Raises:
        SceneError: No valid scene in :data:`MAX_ATTEMPTS` draws (parameters too tight,
            e.g. a map too small for rooms and boxes).
    """
    for attempt in range(MAX_ATTEMPTS):
        lay, transpose = _draw_layout(rng, params)
        if len(lay.rooms) < 2:
            continue
        a, b = _pick_rooms(rng, lay.rooms)
        start, goal = _region_in(rng, a, lay), _region_in(rng, b, lay)
        if start is None or goal is None:
            continue
        static = tuple(_to_world(r, transpose) for r in lay.walls + lay.furniture)
        doors = [_to_world(d, transpose) for d in lay.doors]
        bare = Scene(
            name=name,
            kind="procedural",
            width_m=params.width_m,
            height_m=params.height_m,
            start_region=_to_world(start, transpose),
            goal_region=_to_world(goal, transpose),
            static=static,
        )
        try:
            validate_scene(bare, robot_radius_m, resolution_m)
        except SceneError:
            continue
        boxes = _place_boxes(rng, bare, params, doors, robot_radius_m, resolution_m)
        if boxes is None:
            continue
        scene = Scene(
            name=name,
            kind="procedural",
            width_m=params.width_m,
            height_m=params.height_m,
            start_region=bare.start_region,
            goal_region=bare.goal_region,
            static=static,
            boxes=boxes,
            description=(
                f"Procedural indoor layout: {len(lay.rooms)} rooms, "
                f"{len(lay.doors)} doors, {len(lay.furniture)} furniture blocks, "
                f"{len(boxes)} box(es) on the shortest path."
            ),
            properties={"attempts": attempt + 1, "rooms": len(lay.rooms)},
        )
        try:
            validate_scene(scene, robot_radius_m, resolution_m)
        except SceneError:
            continue
        return scene
    raise SceneError(
        f"procedural scene '{name}': no valid layout in {MAX_ATTEMPTS} attempts "
        f"({params.width_m} x {params.height_m} m, {params.boxes} boxes); "
        "enlarge the map or relax maps.procedural"
    )
