# The quick profile: every stage of the chain at small budgets, so that `namo --profile
# quick repro` finishes in minutes on two cores. NOT the paper's scale: its tables are a
# smoke test of the pipeline, labelled "profile: quick" wherever they appear.
profile: quick

train_stock:
  situations: 600
  procedural_maps: 30
  validation_situations: 40
  validate_every_steps: 10000
  checkpoint_every_steps: 20000
  paper:
    steps: 20000
  improved:
    steps: 20000

eval_stock:
  n: 40
  heldout_n: 40
  heldout_maps: 15

collect_costs:
  n: 30

train_cost:
  epochs: 60
  cv_folds: 3

benchmark:
  n: 4
  n_realistic: 2
