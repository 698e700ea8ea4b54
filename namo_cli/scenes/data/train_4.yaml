# Training scenario train_4 of the paper (Fig. 5), for the stock-region proposal policy;
# coordinates in metres. The figure is not in the paper's text: this layout follows
# its caption (two layouts, each with start and goal swapped).
name: train_4
kind: training
description: >-
  Paper: Fig. 5, training cases for the stock-region proposal network: layout 2 with start
  and goal swapped. An episode plans from a random start in the start region to a random
  goal in the goal region. Layout: a 3 x 2 grid of furnished rooms joined by 0.9 m doors;
  the path from the south-west room to the north-east room crosses the two middle rooms,
  where the two boxes stand, each near a door but not in it.
size_m: [8.0, 6.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [2.6, 0.0, 2.7, 1.0]  # west rooms, east wall (doors)
  - [2.6, 1.9, 2.7, 4.2]
  - [2.6, 5.1, 2.7, 6.0]
  - [5.3, 0.0, 5.4, 0.6]  # east rooms, west wall (doors)
  - [5.3, 1.5, 5.4, 3.9]
  - [5.3, 4.8, 5.4, 6.0]
  - [0.0, 2.9, 0.8, 3.0]  # north / south rooms wall (doors)
  - [1.7, 2.9, 3.6, 3.0]
  - [4.5, 2.9, 8.0, 3.0]
  - [0.0, 4.6, 0.6, 6.0]  # shelves
  - [1.0, 3.2, 2.2, 3.8]  # tables
  - [3.3, 5.3, 4.7, 6.0]
  - [6.0, 1.8, 7.4, 2.4]
  - [7.4, 3.0, 8.0, 4.4]  # cabinets
  - [2.7, 0.0, 3.4, 0.5]
boxes:
  - {name: box1, center_m: [4.75, 3.65], size_m: [0.45, 0.35], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: box2, center_m: [3.3, 2.15], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [6.0, 3.4, 7.3, 5.6]
goal_region: [0.3, 0.3, 2.0, 2.3]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  layout: 2
  swapped: True
  boxes: {box1: on path, box2: on path}
