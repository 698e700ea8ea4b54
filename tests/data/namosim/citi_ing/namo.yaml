map_yaml: citi_ing.yaml
svg_file: citi_ing.svg
agents:
  - id: robot_0
    initial_pose: [6.6, 9.5, 0]
    radius: 0.2
    behavior:
      type: stilman_2005_behavior

