# Evaluation environment d of the paper (Fig. 8, Table II); coordinates in metres.
# The paper's figure is not in its text: this layout is built to the properties
# Table II implies (see properties:). The world is [0, W] x [0, H]; outside is wall.
name: d
kind: evaluation
description: >-
  Paper: environment d of Fig. 8 / Table II; the detour is long (priority bypass 22.3 s vs
  removal 15.0 s). Layout: an office floor whose 1.2 m corridor runs round a courtyard.
  The start is in the south corridor; the goal is in an office whose only door opens onto
  the west corridor. The box stands in the west corridor between the start and that door,
  so the detour goes the other way round the whole courtyard. A lift lobby opens off the
  west corridor just before the box.
size_m: [8.0, 6.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [1.2, 1.2, 6.8, 1.3]  # courtyard block, south wall
  - [1.2, 4.7, 6.8, 4.8]  # courtyard block, north wall
  - [1.2, 1.2, 1.3, 1.5]  # courtyard block, west wall (lift lobby y 1.5-2.5, office door y 3.3-4.2)
  - [1.2, 2.5, 1.3, 3.3]
  - [1.2, 4.2, 1.3, 4.8]
  - [6.7, 1.2, 6.8, 4.8]  # courtyard block, east wall
  - [1.3, 2.5, 3.6, 2.6]  # lift lobby ceiling / goal office floor
  - [2.3, 1.3, 2.4, 2.5]  # lift lobby back wall
  - [2.1, 1.6, 2.3, 2.4]  # lift doors
  - [2.4, 1.3, 3.6, 2.5]  # plant room (no access)
  - [3.5, 2.6, 3.6, 4.7]  # goal office, east wall
  - [2.5, 4.0, 3.5, 4.7]  # desk in the goal office
  - [3.6, 1.3, 6.7, 4.7]  # courtyard (open air, no access)
boxes:
  - {name: box1, center_m: [0.6, 2.75], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [2.7, 0.2, 3.5, 1.0]
goal_region: [1.6, 3.2, 2.4, 3.9]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  detour: long
  expected: removal
  boxes: {box1: remove}
