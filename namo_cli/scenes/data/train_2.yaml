# Training scenario train_2 of the paper (Fig. 5), for the stock-region proposal policy;
# coordinates in metres. The figure is not in the paper's text: this layout follows
# its caption (two layouts, each with start and goal swapped).
name: train_2
kind: training
description: >-
  Paper: Fig. 5, training cases for the stock-region proposal network: layout 1 with start
  and goal swapped. An episode plans from a random start in the start region to a random
  goal in the goal region. Layout: a west room and an east room joined by a 1.2 m corridor
  with offices on both sides; two boxes stand in the corridor, one by an office door, one
  by the east room's door.
size_m: [8.0, 6.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [2.0, 0.0, 2.1, 2.5]  # west room, east wall (door)
  - [2.0, 3.5, 2.1, 6.0]
  - [5.9, 0.0, 6.0, 2.5]  # east room, west wall (door)
  - [5.9, 3.5, 6.0, 6.0]
  - [2.1, 2.3, 3.8, 2.4]  # corridor, south wall (office door)
  - [4.7, 2.3, 5.9, 2.4]
  - [2.1, 3.6, 2.4, 3.7]  # corridor, north wall (office door)
  - [3.3, 3.6, 5.9, 3.7]
  - [4.0, 3.7, 4.1, 6.0]  # north offices partition
  - [4.8, 5.2, 5.9, 6.0]  # desks
  - [2.1, 5.3, 3.0, 6.0]
  - [2.1, 0.0, 3.4, 0.8]
  - [4.8, 0.0, 5.9, 1.2]
  - [0.0, 0.0, 1.0, 1.2]  # cabinets
  - [0.0, 5.2, 1.4, 6.0]
  - [7.0, 0.0, 8.0, 1.0]
  - [6.6, 5.0, 8.0, 6.0]
boxes:
  - {name: box1, center_m: [5.2, 2.95], size_m: [0.35, 0.45], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: box2, center_m: [3.15, 3.0], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [6.4, 2.0, 7.7, 4.0]
goal_region: [0.3, 2.0, 1.6, 4.0]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  layout: 1
  swapped: True
  boxes: {box1: on path, box2: on path}
