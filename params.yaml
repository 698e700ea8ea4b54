# namo parameters: the paper's values (appendix B and C, section IV) and DESIGN.md's
# conventions, one section per concern or stage. `namo params` lists every key with its
# meaning; `--set key=value` overrides one on the command line. Units are in the names.

seed: 0                       # master seed; every stage derives its generators from it
profile: paper                # the paper's budgets; `namo --profile quick ...` labels small ones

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
  pull_lookahead_m: 0.1       # a pull tracks its corners (see sim/pose_follower.py)
  episode_budget_s: 300.0

stock:                        # stock-region proposal (III-B)
  window_px: 80               # local maps 80 x 80 px = 2 x 2 m
  step_px: 2                  # one action moves the candidate 2 px
  max_steps: 30               # N
  proposer: search            # what the strategies use: search | sampling | rl
  social: true                # w scost
  search_window_px: 120       # the baselines' window: the RL policy's reach (30 x 2 px) around the box
  dead_end_window_px: 320     # no detour, no stock pose in reach: search again this wide (0: fail)
  social_weight_m: 1.0
  sampling_n: 50
  rl_config: improved         # the trained configuration `rl` loads: paper | improved
  min_start_goal_m: 2.5       # situations drawn anywhere on a map: start-goal distance
  in_view_test: pulled_open   # a pose in view: the way stays open from where the pull ends
  known_space: true           # no visible stock pose: propose in known free space out of view
  unseen_occupied_p: 0.2      # P(unseen movable) on a wholly unseen stock envelope
  unseen_revisit_s: 10.0      # time lost when it is occupied [s]; penalty = p x unseen share x this

train_stock:                  # stage train-stock (appendix B; PPO of SB3 / sb3-contrib)
  configs: [paper, improved]  # artifacts/stock/<config>/policy_{scost,noscost}.zip
  n_envs: 8
  vec_env: dummy              # dummy: one process (the CNN update dominates); subproc
  n_steps: 256
  batch_size: 256
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  situations: 6000            # training bank (a seed stream of its own)
  training_scene_share: 0.3   # Fig. 5's four cases; the rest on procedural maps
  procedural_maps: 200
  validation_situations: 200  # held-out procedural, for the curve
  validate_every_steps: 50000
  checkpoint_every_steps: 100000
  torch_threads: 1            # per training process
  jobs: 2                     # policies trained at once, one process each
  paper:                      # appendix B as printed
    algorithm: ppo
    encoder: paper            # Conv(5,2,16)+pool, Conv(3,2,32)+pool, FC 64, head 4
    features_dim: 64
    share_features_extractor: true    # one encoder (actor's lr); value head at critic_lr
    step_px: null             # = stock.step_px (2 px)
    feasible_only: false
    mask_revisits: false
    steps: 700000
    actor_lr: 0.0003
    critic_lr: 0.001
    terminal_social_weight: 0.0   # eq. (1) as printed: success pays 0
  improved:                   # what ../shared/notes/stock-rl.md points to
    algorithm: maskable_ppo   # refused moves masked in training and at inference
    encoder: improved         # 4 px patchify + strided conv, no pooling: 10x10 cells of 8 px
    features_dim: 128
    share_features_extractor: true
    step_px: 4
    feasible_only: true
    mask_revisits: true       # nor moves back to a visited pose: no cycles
    steps: 700000
    actor_lr: 0.0003
    critic_lr: 0.001
    # DEPARTURE from eq. (1) as printed (success pays 0): w scost, the success step pays
    # -10 x social cost of the final pose, so the return weighs where the box ends.
    # 10 steps = stock.social_weight_m (1 m) / one 4 px move (0.1 m): the search
    # baseline's distance-vs-social trade-off, chosen by reasoning, not on eval scenes.
    terminal_social_weight: 10.0

eval_stock:                   # stage eval-stock (Table I, Fig. 6)
  n: 300                      # on the Fig. 4 environments, unseen in training
  scenes: [pybullet_1, pybullet_2]
  heldout_n: 300              # generalisation: held-out procedural maps
  heldout_maps: 100
  torch_threads: 1            # APT on one core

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

cost:                         # removal-time estimator input (III-C, appendix C)
  model: linear               # what `ours` uses: linear (ridge) | gbt | linear_lengths | linear_baseline | linear_geom | gbt_geom | mean | cnn (appendix C)
  target: execution_s         # simulated execution time (reproducible); total_s adds wall-clock planning
  mask_px: 40                 # three 40 x 40 masks centred on the robot
  mask_resolution_m: 0.225    # 9 x grid.resolution_m: the window is 9 m, robot, box, stock fit

decision:                     # the decision of `ours`, beyond the paper
  boxes_in_view: true         # cost both options' paths with the seen boxes they touch (around them, or one removal each)
  rest_from: pull_end         # where the rest of the way starts: the planned pull's end | translated (grasp offset moved to the stock pose)

collect_costs:                # stage collect-costs: real removals in pybullet
  n: 1000                     # the paper: 100; more here (removals are cheap); the 100-sample row is on the learning curve
  workers: 2
  tier: simple
  scenes:                     # never the evaluation environments; layout families at seed 9 (benchmark sets: seed 0)
    - train_1
    - train_2
    - train_3
    - train_4
    - borderline_s9_000
    - borderline_s9_001
    - borderline_s9_002
    - borderline_s9_003
    - borderline_s9_004
    - borderline_s9_005
    - borderline_s9_006
    - borderline_s9_007
    - borderline_s9_008
    - borderline_s9_009
    - borderline_s9_010
    - borderline_s9_011
    - doorways_s9_000
    - doorways_s9_001
    - doorways_s9_002
    - doorways_s9_003
    - doorways_s9_004
    - doorways_s9_005
    - doorways_s9_006
    - doorways_s9_007
    - corridor_alcove_s9_000
    - corridor_alcove_s9_001
    - corridor_alcove_s9_002
    - corridor_alcove_s9_003
  procedural_maps: 20         # beyond the paper: procedural layouts too (DESIGN.md)
  box_size_min_m: 0.3
  box_size_max_m: 0.5
  box_yaw_max_rad: 0.0
  removal_budget_s: 60.0
  stock_tolerance_m: 0.1
  max_draws: 300

train_cost:                   # stage train-cost (appendix C)
  epochs: 500
  lr: 0.001
  batch_size: 8
  weight_decay: 0.0
  loss: l1                    # d_abs is what is judged
  augment: true               # 8 rotations/flips of each sample; beyond the paper
  tta: false                  # true: mean over the 8 rotations/flips (~3x slower)
  test_fraction: 0.2          # 80/20 split by sample seed
  cv_folds: 5
  torch_threads: 1

benchmark:                    # stage benchmark (Tables II and III)
  n: 100                      # the paper: 100 test examples per environment
  n_realistic: 10             # the paper's Gazebo tier: 10
  envs: [a, b, c, d, e, f]
  envs_realistic: [A, B, C]
  strategies: [bypass, removal, detour_first, ours, oracle]   # detour_first: namosim's agent
  oracle_max_depth: 6         # decisions searched both ways; then removal / detour-first finish
  workers: 0                  # 0 = the CPU count

realistic:                    # the realistic tier (IV-B: Gazebo + Jackal); each noise 0 = off
  radius_m: 0.25              # Jackal 0.51 x 0.43 m: its length as the disc's diameter
  speed_mps: 0.5
  accel_mps2: 1.0
  yaw_rate_radps: 1.5
  yaw_accel_radps2: 3.0
  turn_efficiency: 0.6        # skid-steer: share of the commanded yaw rate (Husky: 0.31-0.37)
  lidar_range_std_m: 0.02
  localisation_drift_m: 0.02  # bounded random walk (Ornstein-Uhlenbeck) per axis
  localisation_drift_rad: 0.015
  localisation_drift_tau_s: 10.0
  localisation_jitter_m: 0.01
  localisation_jitter_rad: 0.005
  localisation_rate_hz: 10.0
  box_pose_std_m: 0.02        # ARTag-like box-pose estimate
  box_yaw_std_rad: 0.03
  command_noise: 0.1          # relative, on executed v and omega
  command_noise_tau_s: 0.5
  load_failure_prob: 0.1      # per load attempt
  slip_prob: 0.1              # per pull
  grasp_tolerance_m: 0.05
  max_load_attempts: 3
  forced_load_failures: 0     # tests and demos: the first k load attempts fail
  forced_slips: 0             # tests and demos: the first k pulls slip halfway
  slip_scatter_m: 0.05
  pregrasp_m: 0.3
  planning_margin_m: 0.04     # localisation error needs more room than the simple tier's 0.03
  max_replans: 3
  decision_margin_m: 0.04     # stock poses and detours leave this much more room
  traverse_slowdown: 0.028    # traverse estimate = noise-free rollout x 1.028: measured by
                              # namo calibrate-drive (240 drives, dev layouts; 95 % CI 0.023-0.034)

people:                       # pedestrians, both tiers (issue 15); level none = no one walks
  level: none                 # none | light | busy
  light_per_100m2: 3.0        # people per 100 m^2 of free floor
  busy_per_100m2: 10.0
  min_count: 1
  max_count: 40
  speed_min_mps: 1.0          # desired walking speeds ~ U(1.0, 1.4)
  speed_max_mps: 1.4
  radius_m: 0.25
  spawn_clearance_m: 1.0      # from the robot's start
  safety_margin_m: 0.15       # the robot (and a carried box) stops short of a person by this gap
  realistic_follower: creep   # creep (the guard, creeping when held) | guard | dwa (steps aside, more wall contacts)
  creep_speed_mps: 0.1        # creep: closing in on a person nearer than the margin, this slowly,
  creep_margin_m: 0.05        #   down to this gap
  yield_after_s: 5.0          # a wait this long turns into backing away from the nearest person
  yield_speed_mps: 0.2
  pocket_after_s: 5.0         # simple tier: a standoff this long -> give way in a pocket off the person's route
  stuck_replans: 3            # simple tier among people: re-plans after people left the robot stuck
  delay_k_s_m: 6.5            # decision: expected delay = k x density seen x distance [s]; calibrated on borderline

people_bench:                 # stage people: Table V (beyond the paper) and the stock-pose delay study
  envs: [a, b, c, d, e, f]
  levels: [none, light, busy]
  social: [true, false]       # w scost, w/o scost (bypass only w: it never places a box)
  strategies: [bypass, removal, ours, oracle]
  n: 100                      # episodes per scene, level, social setting and strategy
  tier: simple
  delay_level: busy           # people walking past each stock pose afterwards
  delay_duration_s: 120.0
  delay_warmup_s: 10.0
  delay_seeds: 3
  workers: 0

calibrate_drive:              # stage calibrate-drive: the value of realistic.traverse_slowdown
  families: [borderline, doorways, corridor_alcove, stools]
  scene_seed: 9               # development draws: the benchmark's family sets use seed 0
  n: 30                       # layouts per family (240 drives: ~70 s on 2 cores)
  seeds: 2
  workers: 0
