# scripts/train.py --config-name train_expanded: the expanded model (issue 9) — the paper's
# library, the expanded one (sampled and damaged robots) and the damage adaptation one (the
# paper's robots with failed joints, warm-started from their intact gaits), with damage
# features.
defaults:
  - train
  - override features: expanded
  - _self_
extra_libraries:
  - ${hydra:runtime.cwd}/dcgait/data/library_expanded.json
  - ${hydra:runtime.cwd}/dcgait/data/library_adapted.json
