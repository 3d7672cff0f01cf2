# dcgait validate: training variants compared on validation robots that no library
# or test holds (the choice of the expanded model's variant is made here, never on test cells).
defaults:
  - sim: default
  - cpg: default
  - evaluator: pool
  - override hydra/job_logging: dcgait
  - _self_
variants: []       # variant names (the script's docstring lists them); empty: every variant
protocols: false   # instead, compare ways of spending 64 rollouts on the damaged cells
