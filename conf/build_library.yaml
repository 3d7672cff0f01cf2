# scripts/build_library.py: one GA run per library entry; resumable.
defaults:
  - sim: default
  - cpg: default
  - terrain: flat
  - evaluator: pool
  - ga: default
  - library: paper
  - override hydra/job_logging: dcgait
  - _self_
