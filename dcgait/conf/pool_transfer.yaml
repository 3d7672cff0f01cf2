# scripts/pool_transfer.py: one report over the test cells of several runs of
# `dcgait adapt-transfer` (each its own out, the same arms, budget and dcgait design, different
# robots); writes report.md, readme.md, adapt.png and provenance.json to `out`.
defaults:
  - override hydra/job_logging: dcgait
  - _self_
studies:
  - ${hydra:runtime.cwd}/results/adapt_transfer
  - ${hydra:runtime.cwd}/results/adapt_transfer_more
out: ${hydra:runtime.cwd}/results/adapt_transfer_pooled
