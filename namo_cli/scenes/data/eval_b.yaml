# Evaluation environment b of the paper (Fig. 8, Table II); coordinates in metres.
# The paper's figure is not in its text: this layout is built to the properties
# Table II implies (see properties:). The world is [0, W] x [0, H]; outside is wall.
name: b
kind: evaluation
description: >-
  Paper: environment b of Fig. 8 / Table II; the detour is long, so removal is much faster
  (priority bypass 28.2 s vs removal 18.1 s). Layout: two corridors (south 1.0 m, north
  1.0 m) joined at the west end by a 1.0 m service passage and at the east end by a 1.0 m
  passage; the start is in the south corridor and the goal in the north one, both near the
  west end. The box blocks the service passage; the detour loops round the whole office
  block (more than twice the shortest path). An alcove opens off the passage beside the
  box, visible on the way up.
size_m: [8.0, 6.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [1.0, 1.0, 7.0, 1.1]  # south wall of the office block
  - [1.0, 4.9, 3.6, 5.0]  # north wall of the office block (meeting-room door)
  - [4.5, 4.9, 7.0, 5.0]
  - [1.0, 1.0, 1.1, 2.2]  # west wall of the block, alcove opening y 2.2-3.2
  - [1.0, 3.2, 1.1, 5.0]
  - [6.9, 1.0, 7.0, 1.5]  # east wall of the block, store-room door
  - [6.9, 2.4, 7.0, 5.0]
  - [1.1, 2.1, 2.3, 2.2]  # alcove walls
  - [1.1, 3.2, 2.3, 3.3]
  - [2.2, 2.1, 2.3, 3.3]
  - [2.3, 2.8, 6.9, 2.9]  # wall between the store room and the meeting room
  - [3.0, 1.1, 4.2, 1.6]  # shelf in the store room
  - [3.2, 3.5, 5.0, 4.2]  # meeting table
  - [1.1, 3.5, 1.6, 4.8]  # cupboards
boxes:
  - {name: box1, center_m: [0.5, 3.3], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [1.0, 0.15, 1.8, 0.85]
goal_region: [1.0, 5.15, 1.8, 5.85]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  detour: long
  expected: removal
  boxes: {box1: remove}
