# Evaluation environment a of the paper (Fig. 8, Table II); coordinates in metres.
# The paper's figure is not in its text: this layout is built to the properties
# Table II implies (see properties:). The world is [0, W] x [0, H]; outside is wall.
name: a
kind: evaluation
description: >-
  Paper: environment a of Fig. 8 / Table II, one movable box; our method and priority
  removal beat priority bypass, removal being somewhat faster than the detour. Layout: a
  ring of corridors round a central block of rooms. The box stands in the 1.2 m south
  corridor, 4.4 m from the start; the detour climbs the west passage, runs along the north
  corridor and comes down the east passage (about 5 m longer). A copy room opens onto the
  south corridor just before the box: room to stock it.
size_m: [8.0, 6.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [1.3, 1.2, 3.6, 1.3]  # south wall of the central block (copy-room opening x 3.6-4.6)
  - [4.6, 1.2, 6.7, 1.3]
  - [1.3, 1.2, 1.4, 3.4]  # central block, west wall
  - [6.6, 1.2, 6.7, 3.4]  # central block, east wall
  - [1.3, 3.3, 2.0, 3.4]  # north wall of the central block (office doors)
  - [2.9, 3.3, 5.4, 3.4]
  - [6.3, 3.3, 6.7, 3.4]
  - [3.4, 1.3, 3.5, 3.3]  # copy room walls
  - [4.7, 1.3, 4.8, 3.3]
  - [3.5, 2.7, 4.7, 3.3]  # copy machine and paper shelf
  - [1.4, 1.3, 2.8, 1.9]  # desks in the west and east offices
  - [5.2, 1.3, 6.6, 1.9]
  - [0.0, 4.6, 1.0, 4.7]  # north corridor wall with three office doors
  - [1.9, 4.6, 4.0, 4.7]
  - [4.9, 4.6, 6.6, 4.7]
  - [7.5, 4.6, 8.0, 4.7]
  - [2.6, 4.7, 2.7, 6.0]  # office partitions
  - [5.4, 4.7, 5.5, 6.0]
  - [0.2, 5.3, 1.4, 5.9]  # desks
  - [3.2, 5.3, 4.6, 5.9]
  - [6.4, 5.3, 7.8, 5.9]
boxes:
  - {name: box1, center_m: [5.0, 0.6], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [0.2, 0.2, 1.0, 1.0]
goal_region: [7.0, 0.2, 7.8, 1.0]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  detour: medium
  expected: removal
  boxes: {box1: remove}
