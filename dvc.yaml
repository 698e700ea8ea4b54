# The same pipeline as `namo repro`, for DVC users (`dvc repro`); namo itself does not
# need DVC. tests/contract/test_dvc.py keeps these stages in step with namo_cli/pipeline.py.
# The realistic tier shares its stage's files (one dataset, one episodes table), so each
# tiered stage runs both tiers in one command.
stages:
  generate-maps:
    cmd: namo generate-maps
    deps: [namo_cli, stages]
    params: [seed, grid, robot, maps]
    outs: [artifacts/maps/maps.parquet]
  train-stock:
    cmd: namo train-stock
    deps: [namo_cli, stages]
    params: [seed, grid, robot, sensing, social, stock, train_stock, maps]
    outs: [artifacts/stock/paper, artifacts/stock/improved]
  eval-stock:
    cmd: namo eval-stock
    deps: [namo_cli, stages, artifacts/stock/paper, artifacts/stock/improved]
    params: [seed, grid, robot, sensing, social, stock, train_stock, eval_stock, maps]
    outs: [artifacts/stock/table1.parquet, artifacts/stock/table1.md, artifacts/stock/footprints.png]
  collect-costs:
    cmd: namo collect-costs && namo collect-costs --tier realistic
    deps: [namo_cli, stages, artifacts/stock/paper, artifacts/stock/improved]
    params: [seed, grid, robot, sensing, social, sim, stock, cost, collect_costs, realistic]
    outs:
      - artifacts/costs/dataset.parquet:
          persist: true   # resumable: a rerun with a larger n continues
      - artifacts/costs/dataset_realistic.parquet:
          persist: true
  train-cost:
    cmd: namo train-cost && namo train-cost --tier realistic
    deps: [namo_cli, stages, artifacts/costs/dataset.parquet, artifacts/costs/dataset_realistic.parquet]
    params: [seed, cost, collect_costs, train_cost]
    outs:
      - artifacts/costs/cost_net.pt
      - artifacts/costs/cost_net_realistic.pt
      - artifacts/costs/metrics.json
      - artifacts/costs/metrics_realistic.json
  benchmark:
    cmd: namo benchmark && namo benchmark --tier realistic
    deps: [namo_cli, stages, artifacts/costs/cost_net.pt, artifacts/costs/cost_net_realistic.pt]
    params: [grid, robot, sensing, social, sim, stock, cost, decision, benchmark, realistic]
    outs:
      - artifacts/benchmark/episodes.parquet:
          persist: true   # resumable: finished episodes are kept
      - artifacts/benchmark/table2.md
      - artifacts/benchmark/table3.md
  report:
    cmd: namo report
    deps:
      - namo_cli
      - stages
      - artifacts/stock/table1.md
      - artifacts/costs/metrics.json
      - artifacts/benchmark/episodes.parquet
    outs: [artifacts/report/report.md]
