# Pybullet environment 2 of the paper (Fig. 4, right); coordinates in metres.
name: pybullet_2
kind: pybullet
description: >-
  Paper: Fig. 4 (right), a Pybullet environment: random start in the start region, random
  goal in the goal region, one movable box; used for the stock-region proposal evaluation
  (Table I). Layout: a lobby, a 1.1 m corridor east that bends north into the goal room,
  and a store room whose door opens onto the corridor just before the box; every path
  between the regions meets the box.
size_m: [8.0, 6.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [3.2, 1.8, 3.3, 6.0]  # lobby, east wall
  - [3.2, 0.0, 6.6, 0.7]  # corridor, south side
  - [3.3, 1.8, 4.0, 1.9]  # corridor, north wall (store-room door)
  - [5.0, 1.8, 6.5, 1.9]
  - [6.5, 1.8, 6.6, 3.3]  # store room, east wall
  - [3.3, 3.2, 6.5, 3.3]  # store room / goal room wall
  - [3.3, 2.6, 3.9, 3.2]  # shelves in the store room
  - [5.6, 1.9, 6.5, 2.5]
  - [0.0, 0.0, 0.25, 2.0]  # benches, lobby
  - [3.3, 5.8, 5.0, 6.0]  # shelf, goal room
boxes:
  - {name: box1, center_m: [5.4, 1.25], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [0.3, 0.3, 2.8, 5.7]
goal_region: [4.0, 3.5, 7.7, 5.7]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  use: table1
  boxes: {box1: on every path}
