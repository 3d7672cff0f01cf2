# The factor graph at the optimum of its objective (Newton) with the context-dependent
# weights shrunk toward the library's level frequencies: L2 1e-4 on every weight and 1e-2 on
# those of the context features other than the behavior's, the pair the 10 validation
# contexts chose among 17 (`dcgait train held_out=true train=shrunk`, results/held_out/).
# The paper's configuration stays conf/train/default.yaml.
defaults:
  - default
  - _self_
optimizer: newton
dtype: float64
context_l2: 1.0e-2
