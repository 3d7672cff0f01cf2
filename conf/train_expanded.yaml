# scripts/train.py --config-name train_expanded: the expanded model (issue 9) — the paper's
# library and the expanded one (sampled and damaged robots), with damage features.
defaults:
  - train
  - override features: expanded
  - _self_
extra_libraries:
  - ${hydra:runtime.cwd}/dcgait/data/library_expanded.json
