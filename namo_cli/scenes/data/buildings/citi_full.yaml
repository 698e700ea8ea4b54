# Imported by `namo import-scene citi_full_namo.yaml` (namosim-yaml); coordinates in metres,
# the scene frame's y up (SVG y down flipped). properties.source says from what.
name: citi_full
kind: custom
description: >-
  Imported from the namosim YAML scenario citi_full_namo.yaml: 2 movable(s) (0 polygon(s)), 0 wall rectangle(s),
  walls and map as an occupancy image. Start and goal: the squares inscribed in a robot disc of 0.200
  m there.
size_m: [25.5, 21.6]
static: []
boxes:
  - {name: box_0, center_m: [20.221705250000007, 6.715964250000001], size_m: [0.25587761986211177, 0.25587761986211],
    yaw_rad: 0.104715847525, mass_kg: 5.0}
  - {name: box_1, center_m: [19.864210000000003, 9.459298], size_m: [0.3500000636664353, 0.3500000636664353],
    yaw_rad: 0.069812396047, mass_kg: 5.0}
start_region: [20.849847962670115, 3.743763106765017, 21.132690675144733, 4.026605819239636]
goal_region: [16.999851375474027, 9.016283934586701, 17.282694087948645, 9.29912664706132]
static_map: citi_full.map.yaml
properties:
  source:
    format: namosim-yaml
    file: citi_full_namo.yaml
    sha256_16: 0e5902c61c8e3ca9
    map: citi_full.yaml
    map_sha256_16: b6cb16b2772c7675
    robot: robot_0
    goal: goal_0
    robot_radius_m: 0.2
    not_imported: []
