# Realistic environment B of the paper (Fig. 9, Table III; Gazebo there, the noisy
# tier here); coordinates in metres. The paper's figure is not in its text: this layout
# is built to the properties Table III implies (see properties:).
name: B
kind: realistic
description: >-
  Paper: environment B of Fig. 9 / Table III, two movable boxes; our method removes the
  first and bypasses the second (ours 60.6 s), priority removal removes both (68.9 s) and
  priority bypass detours round both (76.5 s). Layout: a west wing whose corridors form a
  ring round a block of offices, and an open-plan hall to the east entered only from the
  south corridor. box1 blocks the 1.1 m south corridor between the start and the hall
  entrance, so its detour goes round the whole ring (about 10 m longer); a closet opens
  off the corridor just before it. box2 stands in the open hall, where walking round it is
  cheap.
size_m: [16.0, 10.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [1.2, 1.1, 2.0, 1.2]  # south corridor, north wall (closet opening x 2.0-3.0)
  - [3.0, 1.1, 6.0, 1.2]
  - [1.9, 1.2, 2.0, 2.3]  # closet
  - [3.0, 1.2, 3.1, 2.3]
  - [1.9, 2.2, 3.1, 2.3]
  - [1.2, 1.1, 1.3, 5.4]  # wing offices, west wall
  - [1.2, 5.3, 3.0, 5.4]  # wing offices, north wall (door)
  - [3.9, 5.3, 6.0, 5.4]
  - [5.9, 1.1, 6.0, 5.4]  # wing offices, east wall
  - [1.3, 3.0, 2.4, 5.2]  # desks
  - [3.6, 1.2, 5.8, 2.0]
  - [4.2, 3.4, 5.8, 4.4]
  - [0.0, 6.5, 1.4, 6.6]  # north offices, front wall (doors)
  - [2.3, 6.5, 4.4, 6.6]
  - [5.3, 6.5, 7.2, 6.6]
  - [3.6, 6.6, 3.7, 10.0]  # north offices partition
  - [0.2, 9.2, 2.4, 9.9]  # desks
  - [4.0, 9.2, 6.4, 9.9]
  - [7.1, 1.1, 7.2, 10.0]  # hall, west wall (entrance from the south corridor, y 0-1.1)
  - [8.6, 2.6, 10.6, 3.4]  # desk rows
  - [8.6, 5.0, 10.6, 5.8]
  - [12.4, 0.0, 13.2, 6.2]  # shelving, low partition
  - [14.4, 2.6, 16.0, 3.4]  # desk rows
  - [14.4, 5.0, 16.0, 5.8]
  - [8.6, 7.6, 10.6, 8.4]
  - [7.2, 9.4, 8.4, 10.0]  # printer
boxes:
  - {name: box1, center_m: [3.4, 0.55], size_m: [0.45, 0.45], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: box2, center_m: [13.7, 7.6], size_m: [0.45, 0.45], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [0.2, 0.15, 1.0, 0.95]
goal_region: [14.8, 8.4, 15.8, 9.4]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  detour: box1 long, box2 short
  expected: remove box1, bypass box2
  boxes: {box1: remove, box2: bypass}
