# Imported by `namo import-scene citi_lab_base.svg` (namosim-svg); coordinates in metres,
# the scene frame's y up (SVG y down flipped). properties.source says from what.
name: citi_lab
kind: custom
description: >-
  Imported from the namosim SVG scenario citi_lab_base.svg: 28 movable(s) (0 polygon(s)), 0 wall rectangle(s),
  walls and map as an occupancy image. Start and goal: the squares inscribed in a robot disc of 0.273
  m there.
size_m: [22.499999, 22.396551]
static: []
boxes:
  - {name: square_box, center_m: [2.778125, 6.085417], size_m: [0.5858880000000002, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-7, center_m: [3.6777084, 8.810626], size_m: [0.5858879999999997, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-4, center_m: [5.900208300000001, 8.572500000000002], size_m: [0.5858879999999997,
      0.5852880000000003], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-9, center_m: [9.71020815, 7.646459], size_m: [0.5858876999999989, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-97, center_m: [12.117916000000001, 2.7781259999999994], size_m: [0.5858879999999989,
      0.5852880000000007], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-5, center_m: [10.424583, 5.688542], size_m: [0.5858880000000006, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-96, center_m: [5.3181247, 2.592917], size_m: [0.5858880000000006, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-43, center_m: [6.006041699999999, 4.101042], size_m: [0.5858879999999997, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-8, center_m: [3.095625, 2.0372920000000008], size_m: [0.5858879999999997, 0.585287999999998],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-40, center_m: [15.160625, 3.8629170000000004], size_m: [0.5858880000000006, 0.5852880000000007],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-2, center_m: [14.419792000000001, 8.678334], size_m: [0.5858879999999989, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-6, center_m: [13.520208, 9.207501], size_m: [0.5858880000000006, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-51, center_m: [18.944167, 10.556875999999999], size_m: [0.5858879999999971, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-64, center_m: [19.605625, 9.842500000000001], size_m: [0.5858879999999971, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-86, center_m: [19.552708000000003, 8.096250999999999], size_m: [0.5858880000000006,
      0.5852880000000003], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-0, center_m: [2.487083, 18.309167000000002], size_m: [0.5858879999999997, 0.585288000000002],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-03, center_m: [2.6900231000000003, 16.284044549999997], size_m: [0.5858880000000002,
      0.5852879000000009], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-640, center_m: [5.3710417, 17.62125065], size_m: [0.5858880000000006, 0.5852878999999973],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-76, center_m: [5.212291700000001, 16.218959050000002], size_m: [0.5858880000000006,
      0.5852879000000009], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-435, center_m: [10.0277082, 17.25083405], size_m: [0.5858876000000013, 0.5852879000000009],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-641, center_m: [12.54125, 19.10291745], size_m: [0.5858880000000006, 0.5852879000000009],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-87, center_m: [17.277290999999998, 18.520834049999998], size_m: [0.5858880000000006,
      0.5852879000000009], yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-1, center_m: [19.685000000000002, 18.36208405], size_m: [0.5858880000000006, 0.5852879000000009],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-862, center_m: [20.955, 18.75895905], size_m: [0.5858880000000006, 0.5852879000000009],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-47, center_m: [14.208124999999999, 16.48354235], size_m: [0.5858879999999989, 0.5852878999999973],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-93, center_m: [15.028333, 15.74270905], size_m: [0.5858880000000006, 0.5852879000000009],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-92, center_m: [0.767291685, 11.482917], size_m: [0.58588803, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
  - {name: square_box-83, center_m: [2.8839584, 11.244792], size_m: [0.5858880000000002, 0.5852880000000003],
    yaw_rad: 0.0, mass_kg: 5.0}
start_region: [0.7822211571207358, 12.632221153208791, 1.1677788371307256, 13.01777883321878]
goal_region: [17.36585766525327, 15.819758706492088, 17.751415345263258, 16.205316386502076]
static_map: citi_lab.map.yaml
properties:
  source:
    format: namosim-svg
    file: citi_lab_base.svg
    sha256_16: 41adbbb4923d8fd9
    cell_size_cm: 5.0
    robot: robot_0
    goal: robot_0_goal_0
    robot_radius_m: 0.2726
    walls: 3
    not_imported: [agent robot_1]
