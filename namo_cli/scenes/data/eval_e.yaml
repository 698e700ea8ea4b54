# Evaluation environment e of the paper (Fig. 8, Table II); coordinates in metres.
# The paper's figure is not in its text: this layout is built to the properties
# Table II implies (see properties:). The world is [0, W] x [0, H]; outside is wall.
name: e
kind: evaluation
description: >-
  Paper: environment e of Fig. 8 / Table II; the detour is short, so bypassing is fastest
  and our method adapts (bypass 15.3 s, removal 16.2 s, ours 15.3 s). Layout: an open
  lobby with two rows of pillars, a reception desk and offices along the north wall. The
  box stands in the middle of the lobby on the straight line from start to goal; walking
  round it adds only a few tens of centimetres.
size_m: [8.0, 6.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [0.0, 4.9, 1.2, 5.0]  # north offices, front wall with doors
  - [2.1, 4.9, 5.9, 5.0]
  - [6.8, 4.9, 8.0, 5.0]
  - [4.0, 5.0, 4.1, 6.0]  # office partition
  - [0.2, 5.4, 1.0, 5.9]  # desks
  - [4.4, 5.4, 5.6, 5.9]
  - [1.8, 1.2, 2.2, 1.6]  # pillars
  - [1.8, 3.7, 2.2, 4.1]
  - [3.8, 1.2, 4.2, 1.6]
  - [3.8, 3.7, 4.2, 4.1]
  - [5.8, 1.2, 6.2, 1.6]
  - [5.8, 3.7, 6.2, 4.1]
  - [2.8, 0.0, 5.2, 0.6]  # reception desk
  - [0.0, 0.0, 1.0, 1.0]  # sofa and plants
  - [7.2, 0.0, 8.0, 1.4]
boxes:
  - {name: box1, center_m: [4.0, 2.65], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [0.3, 2.25, 1.1, 3.05]
goal_region: [6.9, 2.25, 7.7, 3.05]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  detour: short
  expected: bypass
  boxes: {box1: bypass}
