# Realistic environment C of the paper (Fig. 9, Table III; Gazebo there, the noisy
# tier here); coordinates in metres. The paper's figure is not in its text: this layout
# is built to the properties Table III implies (see properties:).
name: C
kind: realistic
description: >-
  Paper: environment C of Fig. 9 / Table III, two movable boxes; priority bypass fails,
  since no detour exists round the first box, and our method removes the first and
  bypasses the second (ours 95.8 s vs removal 105.1 s). Layout: two buildings joined by a
  single covered passage, 1.0 m wide where box1 (0.5 m) stands, so it blocks the only way
  across; a recess at the passage's west end holds the stock space. The start is in a
  north-west office, the goal in a north-east office; box2 stands in the east building's
  open-plan hall, where walking round it is cheap.
size_m: [16.0, 12.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [7.4, 3.1, 9.0, 12.0]  # outside between the buildings (no access)
  - [7.4, 0.0, 9.0, 1.0]  # passage, south side
  - [8.3, 2.0, 9.0, 3.1]  # passage, north side (the recess is x 7.4-8.3, y 2.0-3.0)
  - [7.4, 3.0, 8.3, 3.1]
  - [0.0, 7.6, 1.2, 7.7]  # north offices, front wall (doors)
  - [2.1, 7.6, 3.9, 7.7]
  - [4.8, 7.6, 6.2, 7.7]
  - [3.0, 7.7, 3.1, 12.0]  # north offices partition
  - [6.1, 7.6, 6.2, 12.0]  # north offices, east wall
  - [6.2, 7.7, 7.4, 12.0]  # stairwell
  - [0.2, 11.2, 2.2, 11.8]  # desks
  - [3.8, 11.2, 5.6, 11.8]
  - [0.0, 6.4, 2.4, 6.5]  # conference room, north wall (door)
  - [3.3, 6.4, 6.2, 6.5]
  - [6.1, 0.0, 6.2, 1.6]  # store and conference rooms, east wall (store door)
  - [6.1, 2.5, 6.2, 6.5]
  - [0.0, 3.2, 6.1, 3.3]  # store / conference partition
  - [1.2, 4.3, 4.4, 5.3]  # conference table
  - [0.2, 0.2, 2.0, 1.2]  # shelves in the store
  - [3.2, 0.2, 5.9, 0.8]
  - [10.4, 2.8, 12.4, 3.6]  # desk rows
  - [10.4, 5.6, 12.4, 6.4]
  - [13.6, 2.8, 16.0, 3.6]
  - [9.0, 8.0, 11.8, 8.8]  # kitchenette
  - [12.6, 8.4, 13.0, 8.5]  # goal office, south wall (door)
  - [13.9, 8.4, 16.0, 8.5]
  - [12.6, 8.4, 12.7, 12.0]  # goal office, west wall
  - [15.0, 9.8, 16.0, 11.4]  # desk, goal office
boxes:
  - {name: box1, center_m: [8.55, 1.5], size_m: [0.5, 0.5], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: box2, center_m: [10.7, 4.65], size_m: [0.45, 0.45], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [0.6, 9.4, 1.6, 10.4]
goal_region: [13.6, 10.6, 14.6, 11.6]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  detour: box1 none, box2 short
  expected: remove box1, bypass box2
  boxes: {box1: remove, box2: bypass}
