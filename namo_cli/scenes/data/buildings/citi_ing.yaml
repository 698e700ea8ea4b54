# Imported by `namo import-scene namo.yaml` (namosim-yaml); coordinates in metres,
# the scene frame's y up (SVG y down flipped). properties.source says from what.
name: citi_ing
kind: custom
description: >-
  Imported from the namosim YAML scenario namo.yaml: 2 movable(s) (0 polygon(s)), 0 wall rectangle(s),
  walls and map as an occupancy image. Start and goal: the squares inscribed in a robot disc of 0.200
  m there.
size_m: [10.75, 12.100000000000001]
static: []
boxes:
  - {name: box_0, center_m: [6.3182945, 5.939683500000003], size_m: [0.2558772478202158, 0.2558772478202158],
    yaw_rad: -0.191987489352, mass_kg: 5.0}
  - {name: box_0-6, center_m: [6.2288885, 3.775555000000001], size_m: [0.35000005314644067, 0.35000005314644067],
    yaw_rad: -0.19198721163, mass_kg: 5.0}
start_region: [6.45857864376269, 9.35857864376269, 6.741421356237309, 9.64142135623731]
goal_region: [7.264143965588925, 4.680589845484255, 7.5469866780635435, 4.963432557958874]
static_map: citi_ing.map.yaml
properties:
  source:
    format: namosim-yaml
    file: namo.yaml
    sha256_16: 604a2eea6397b1fd
    map: citi_ing.yaml
    map_sha256_16: 6c0a1a8013655d41
    robot: robot_0
    goal: goal_0
    robot_radius_m: 0.2
    not_imported: []
