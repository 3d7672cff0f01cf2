# scripts/reproduce.py: the paper's Figs. 5-6 and beyond, into the Hydra run directory.
defaults:
  - experiment: paper
  - sim: default
  - cpg: default
  - terrain: flat
  - evaluator: pool
  - train: default
  - _self_
library_file: ${hydra:runtime.cwd}/dcgait/data/library.json
checkpoint: ${hydra:runtime.cwd}/dcgait/data/model.pt
# GA gaits for heights the library lacks are learned once and kept here.
cache: ${hydra:runtime.cwd}/checkpoints/experiment_ga_cache.json
