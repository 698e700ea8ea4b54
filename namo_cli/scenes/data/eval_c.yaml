# Evaluation environment c of the paper (Fig. 8, Table II); coordinates in metres.
# The paper's figure is not in its text: this layout is built to the properties
# Table II implies (see properties:). The world is [0, W] x [0, H]; outside is wall.
name: c
kind: evaluation
description: >-
  Paper: environment c of Fig. 8 / Table II, one movable box; removal is somewhat faster
  than the detour (priority bypass 18.7 s vs removal 16.5 s). Layout: two open-plan rooms
  either side of a stairwell/restroom core, joined by a 1.1 m passage along the south wall
  and a 1.4 m one along the north wall. The box stands in the south passage; the detour
  goes up through the west room, along the north passage and down the east room (about 5.5
  m longer). A cleaning closet opens onto the south passage just before the box.
size_m: [8.0, 6.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [3.0, 1.1, 3.2, 1.2]  # south passage, north wall (cleaning-closet opening x 3.2-4.1)
  - [4.1, 1.1, 5.0, 1.2]
  - [3.0, 4.5, 5.0, 4.6]  # north passage, south wall
  - [3.0, 1.1, 3.1, 4.6]  # service core, west and east walls
  - [4.9, 1.1, 5.0, 4.6]
  - [3.1, 2.1, 4.2, 2.2]  # cleaning closet
  - [4.1, 1.2, 4.2, 2.2]
  - [3.1, 3.0, 4.9, 3.1]  # stairwell / restroom partition
  - [3.1, 3.1, 4.9, 4.5]  # stairwell
  - [1.0, 2.6, 2.2, 3.4]  # desk cluster, west room
  - [0.0, 4.6, 0.6, 6.0]  # cabinets
  - [5.8, 2.6, 7.0, 3.4]  # desk cluster, east room
  - [7.4, 4.0, 8.0, 6.0]  # cabinets
boxes:
  - {name: box1, center_m: [4.3, 0.55], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [0.3, 0.15, 1.1, 0.95]
goal_region: [6.9, 0.15, 7.7, 0.95]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  detour: medium
  expected: removal
  boxes: {box1: remove}
