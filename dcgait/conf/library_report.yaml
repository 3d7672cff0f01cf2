# dcgait report: the library's GA gaits against uniformly random gaits.
defaults:
  - sim: default
  - cpg: default
  - terrain: flat
  - evaluator: pool
  - library: paper     # library.path: the library file (as for train and build-library)
  - override hydra/job_logging: dcgait
  - _self_
random_candidates: 64  # uniform, symmetric K with zero diagonal, the paper's ranges
rollouts: 8            # seeded rollouts of each GA gait (median)
coupling_draws: 4      # random symmetric K per entry, with the entry's own a, b
seed: 1000000          # first evaluation seed (GA runs train on seeds below 1,000,000)
