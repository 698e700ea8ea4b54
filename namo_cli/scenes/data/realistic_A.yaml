# Realistic environment A of the paper (Fig. 9, Table III; Gazebo there, the noisy
# tier here); coordinates in metres. The paper's figure is not in its text: this layout
# is built to the properties Table III implies (see properties:).
name: A
kind: realistic
description: >-
  Paper: environment A of Fig. 9 / Table III, one movable box in the passage; the detour
  is long, so our method removes the box as priority removal does (removal 53.0 s, ours
  54.0 s) and priority bypass is about 20 s slower (76.6 s). Layout: an office floor with
  a south and a north corridor joined by a 1.1 m west passage and a 1.4 m east passage.
  The start office opens onto the south corridor and the goal office onto the north one,
  both near the west end; the box stands in the west passage, so the detour runs the
  length of the floor and back. A recess opens off the passage just before the box.
size_m: [16.0, 10.0]
static:  # axis-aligned rectangles [x_min, y_min, x_max, y_max] [m]
  - [1.1, 1.2, 4.4, 1.3]  # south corridor, north wall (start-office door)
  - [5.4, 1.2, 14.6, 1.3]
  - [1.1, 8.7, 4.4, 8.8]  # north corridor, south wall (goal-office door)
  - [5.4, 8.7, 14.6, 8.8]
  - [1.1, 1.2, 1.2, 3.7]  # west passage, east wall (recess opening y 3.7-4.8)
  - [1.1, 4.8, 1.2, 8.8]
  - [14.5, 1.2, 14.6, 4.4]  # east passage, west wall (central corridor mouth)
  - [14.5, 5.6, 14.6, 8.8]
  - [1.2, 1.3, 2.5, 3.6]  # stairwell
  - [1.2, 3.6, 2.6, 3.7]  # recess
  - [1.2, 4.8, 2.6, 4.9]
  - [2.5, 3.6, 2.6, 4.9]
  - [1.2, 4.9, 2.5, 8.7]  # archive
  - [2.5, 1.3, 2.6, 8.7]  # office block, west wall
  - [6.4, 1.3, 6.5, 4.5]  # office block, east wall (meeting-room door)
  - [6.4, 5.5, 6.5, 8.7]
  - [2.6, 4.0, 6.4, 4.1]  # start office, north wall
  - [2.6, 5.9, 6.4, 6.0]  # goal office, south wall
  - [2.6, 1.3, 3.8, 2.1]  # desks
  - [5.6, 2.4, 6.4, 3.9]
  - [2.6, 7.9, 3.8, 8.7]
  - [5.6, 6.0, 6.4, 7.5]
  - [3.4, 4.6, 5.4, 5.4]  # meeting table
  - [6.5, 4.3, 7.6, 4.4]  # central corridor, south wall (office doors)
  - [8.5, 4.3, 11.6, 4.4]
  - [12.5, 4.3, 14.5, 4.4]
  - [6.5, 5.6, 8.4, 5.7]  # central corridor, north wall (office doors)
  - [9.3, 5.6, 12.4, 5.7]
  - [13.3, 5.6, 14.5, 5.7]
  - [10.2, 1.3, 10.3, 4.3]  # office partitions
  - [10.2, 5.7, 10.3, 8.7]
  - [7.0, 1.3, 9.2, 2.1]  # desks
  - [11.2, 1.3, 13.6, 2.1]
  - [7.0, 7.9, 9.8, 8.6]
  - [10.8, 7.9, 12.2, 8.6]
  - [15.4, 2.2, 16.0, 4.2]  # lockers
  - [15.4, 6.0, 16.0, 8.0]
boxes:
  - {name: box1, center_m: [0.55, 5.3], size_m: [0.45, 0.45], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [4.2, 2.8, 5.2, 3.8]
goal_region: [4.2, 6.1, 5.2, 7.1]
properties:  # design intent, checked by tests/unit/test_scene_files.py
  detour: long
  expected: removal
  boxes: {box1: remove}
