# scripts/modes_study.py: the gait-mode model (dcgait.gait_modes) in sample, with one context
# held out and with one robot held out, against retrieval and the paper's factor graph, first
# beam against first gait, on fresh rollouts; writes CSVs, report.md and provenance.json to `out`.
defaults:
  - terrain: flat
  - sim: default
  - cpg: default
  - evaluator: pool
  - train: default     # the paper's factor graph, retrained without the held-out robot
  - library: paper
  - model: modes       # the settings every design below starts from
  - override hydra/job_logging: dcgait
  - _self_
checkpoint: ${data:model.pt}   # the paper's model: its features, and its in-sample beams
seed: 1400000        # SeedPlan base: every gait on the fresh seeds 1,400,200 + i
fresh_rollouts: 12
split_seed: 0        # validation and test contexts, as the paper study splits them
# Designs (overrides of `model`) judged on the held-out study's validation contexts; the best
# mean effect against retrieval's first gait is *the* design, then judged on the test contexts.
designs:
  l2_0.001: {}
  l2_0.01: {l2: 0.01}
  l2_0.1: {l2: 0.1}
  similarity_0.25: {similarity: 0.25}
  similarity_1: {similarity: 1.0}
  similarity_1_l2_0.01: {similarity: 1.0, l2: 0.01}
bootstrap_resamples: 2000
non_inferiority_margin: 0.05
out: ${hydra:runtime.cwd}/results/modes
report_only: false   # only summary.json and report.md again, from out/rollouts.csv
