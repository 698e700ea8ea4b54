# Evaluation environment f of the paper (Fig. 8, Table II); coordinates in metres.
# The paper's figure is not in its text: this layout is built to the properties
# Table II implies (see properties:). The world is [0, W] x [0, H]; outside is wall.
name: f
kind: evaluation
description: >-
  Paper: environment f of Fig. 8 / Table II, two movable boxes on the shortest path; our
  method removes the first and bypasses the second, which is fastest (bypass 23.4 s,
  removal 21.0 s, ours 18.0 s). Layout: a west wing whose 1.1 m south corridor leads into
  an open hall. box1 blocks the corridor (the detour climbs the 1.2 m west passage, runs
  along the north corridor and crosses the hall, several metres longer); a closet in the
  corridor's north wall, just before box1, holds the stock space. box2 stands in the open
  hall, where walking round it is cheap.
size_m: [8.0, 6.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [1.2, 1.1, 2.2, 1.2]  # south corridor, north wall (closet opening x 2.2-3.2)
  - [3.2, 1.1, 4.5, 1.2]
  - [2.1, 1.2, 2.2, 2.3]  # closet
  - [3.2, 1.2, 3.3, 2.3]
  - [2.1, 2.2, 3.3, 2.3]
  - [3.3, 1.2, 4.5, 2.4]  # server room
  - [1.2, 1.1, 1.3, 4.9]  # office, west wall
  - [1.2, 4.8, 2.2, 4.9]  # office, north wall (door)
  - [3.1, 4.8, 4.5, 4.9]
  - [1.3, 3.4, 2.1, 4.7]  # desks
  - [3.2, 3.6, 4.4, 4.4]
  - [4.5, 1.05, 4.6, 4.9]  # hall, west wall (south and north openings)
  - [5.6, 2.7, 7.0, 3.5]  # tables in the hall
  - [5.6, 4.3, 7.0, 5.1]
  - [7.5, 3.0, 8.0, 6.0]  # shelves
boxes:
  - {name: box1, center_m: [3.7, 0.55], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: box2, center_m: [6.1, 0.75], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [0.2, 0.15, 1.0, 0.95]
goal_region: [6.9, 0.9, 7.7, 1.7]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  detour: box1 long, box2 short
  expected: remove box1, bypass box2
  boxes: {box1: remove, box2: bypass}
