# dcgait train --config-name train_expanded: the expanded model — the paper's
# library, the expanded one (sampled and damaged robots) and the damage adaptation one (the
# paper's robots with failed joints, warm-started from their intact gaits), with damage
# features.
defaults:
  - train
  - override features: expanded
  - _self_
extra_libraries:
  - ${data:library_expanded.json}
  - ${data:library_adapted.json}
# 10x the paper model's L2, chosen on the validation cells of dcgait validate
# (variant expanded_adapted_l2x10; README "Beyond the paper"): with the default 1e-4 the
# damage weights fit the few examples per joint (damaged-cell mean gain +0.039 against +0.148).
train:
  l2: 1.0e-3
