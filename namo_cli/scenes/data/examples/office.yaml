# A scene on a real map: the static part is a ROS map_server occupancy image
# (office_map.pgm + office_map.yaml, 0.05 m/px, drawn like a lidar map: walls, desk
# legs, unknown space under desks and outside the building). Unknown cells count as
# obstacles for planning. Boxes, regions and any extra rectangles go on top.
name: office
kind: custom
description: >-
  Example of a real map as the static part: a 10 m x 8 m office floor, a 1.2 m central
  corridor with four offices on each side and a copier bay north of it. The box stands in
  the corridor just past the copier bay, between the south-west office (start) and the
  north-east office (goal); the offices have one door each, so there is no way round it.
size_m: [10.0, 8.0]
static_map: office_map.yaml  # relative to this file
static:  # extra rectangles on top of the map [x_min, y_min, x_max, y_max] [m]
  - [2.9, 6.9, 3.0, 7.6]  # a coat stand by the north-west office wall
boxes:
  - {name: box1, center_m: [6.8, 4.1], size_m: [0.4, 0.4], yaw_rad: 0.0, mass_kg: 5.0}
start_region: [1.0, 1.8, 2.0, 2.8]
goal_region: [8.5, 5.4, 9.3, 6.2]
properties:
  detour: none
  expected: removal
  boxes: {box1: remove}
