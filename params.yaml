# namo parameters: the paper's values (appendix B and C, section IV) and DESIGN.md's
# conventions, one section per concern or stage. `namo params` lists every key with its
# meaning; `--set key=value` overrides one on the command line. Units are in the names.

seed: 0                       # master seed; every stage derives its generators from it

grid:
  resolution_m: 0.025         # 80 px = 2 m, as in the paper (III-B)

robot:                        # holonomic base (the PR2 base is omnidirectional)
  radius_m: 0.25
  speed_mps: 0.5              # bypass cost = detour length / speed (III-C)
  accel_mps2: 1.0
  yaw_rate_radps: 1.5

sensing:
  lidar_rays: 360
  lidar_range_m: 5.0
  detection_range_m: 2.0      # a box is "detected" within this range (IV-A.1)

social:                       # eq. (2)-(3), after Renault et al. [4]
  allowance: half_width       # d_obs, as the public code of [4]; `paper_double` = 2 d_obs (eq. 3)
  decay_per_m: 0.5987369392383787   # 0.95 per 0.1 m step of the public code
  f_conv_allowance_m: [0.0, 0.275, 0.45, 0.70, 0.90, 1.20, 1.50]
  f_conv_cost:        [1.0, 1.0,   0.90, 0.78, 0.70, 0.60, 0.50]

sim:                          # pybullet, DIRECT, fixed step
  time_step_s: 0.016666666666666666
  box_friction: 0.5
  base_max_force_n: 300.0
  grip_max_force_n: 200.0     # above mu m g = 24.5 N for a 5 kg box
  arm_motion_s: 1.0           # one load or unload arm motion (simulated)
  grasp_standoff_m: 0.05
  goal_tolerance_m: 0.1
  follower_kp: 2.0
  follower_ki: 0.0
  follower_kd: 0.1
  lookahead_m: 0.3
  episode_budget_s: 300.0

stock:                        # stock-region proposal (III-B)
  window_px: 80               # local maps 80 x 80 px = 2 x 2 m
  step_px: 2                  # one action moves the candidate 2 px
  max_steps: 30               # N
  proposer: search            # what the strategies use: search | sampling | rl
  social: true                # w scost
  search_window_px: 120       # the baselines' window: the RL policy's reach (30 x 2 px) around the box
  social_weight_m: 1.0
  sampling_n: 50

maps:                         # stage generate-maps
  random_count: 0             # procedural layouts beside the paper's 15 scenes
  procedural:
    width_m: 8.0
    height_m: 6.0
    corridor_width_min_m: 0.8
    corridor_width_max_m: 1.6
    door_width_m: 0.9
    wall_thickness_m: 0.1
    box_size_min_m: 0.3
    box_size_max_m: 0.5
    clutter_max: 3
    boxes: 1
