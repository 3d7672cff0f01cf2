# scripts/infer_study.py: the default `infer` against the nearest library gait, judged on fresh
# rollouts, over presets x obstacle heights; writes CSV, report.md and provenance.json to `out`.
defaults:
  - terrain: flat
  - sim: default
  - cpg: default
  - evaluator: pool
  - search: default    # the proposals and rollouts of the job being measured
  - model: modes       # and its model (as dcgait infer's defaults)
  - library: paper     # library.path: the gaits retrieval proposes
  - override hydra/job_logging: dcgait
  - _self_
checkpoint: null     # null: the shipped model of the `model` group (as dcgait infer)
behavior: walk
presets: [normal, tall, tall_short_middle, normal_long_middle, asymmetric]
obstacle_heights: [0.0, 0.02, 0.05]
runs: 4                    # independent jobs per cell (run r on the seeds of search.seed + 1000 r)
fresh_rollouts: 24         # per gait and run, on the run's SeedPlan fresh seeds: seeds the job never used
bootstrap_resamples: 9999  # scipy.stats.bootstrap, percentile CI
bootstrap_seed: 0
non_inferiority_margin: 0.05  # "non-inferior": the across-cells CI's lower end above -margin
out: ${hydra:runtime.cwd}/results/infer
report_only: false   # rewrite out/report.md from its CSVs and provenance.json (the run's config)
