# Pybullet environment 1 of the paper (Fig. 4, left); coordinates in metres.
name: pybullet_1
kind: pybullet
description: >-
  Paper: Fig. 4 (left), a Pybullet environment: the robot starts at random in the start
  region, its goal is drawn at random in the goal region, one movable box; used for the
  stock-region proposal evaluation (Table I). Layout: two rooms joined by a 1.2 m corridor
  with a recess on its north side; the box stands in the corridor past the recess, so
  every path between the regions meets it, from varied directions.
size_m: [8.0, 6.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [3.0, 0.0, 5.0, 2.4]  # service block south of the corridor
  - [3.0, 4.7, 5.0, 6.0]  # service block north of the corridor
  - [4.3, 3.6, 5.0, 4.7]  # recess x 3.0-4.3, y 3.6-4.6 north of the corridor
  - [3.0, 4.6, 4.3, 4.7]
  - [0.0, 0.0, 1.2, 0.3]  # cabinets
  - [0.0, 5.7, 2.0, 6.0]
  - [6.8, 0.0, 8.0, 0.3]
  - [7.8, 2.0, 8.0, 4.0]
boxes:
  - {name: box1, center_m: [4.6, 3.0], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [0.3, 0.4, 2.6, 5.6]
goal_region: [5.5, 0.4, 7.7, 5.6]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  use: table1
  boxes: {box1: on every path}
