# A build small enough for tests and smoke runs (seconds).
rollouts: 40
cells: 40
samples: 2000
batch_size: 6
sigma: 0.1
iso_sigma: 0.05
line_sigma: 0.2
confirm_rollouts: 3
seed: 0
qd_score_offset: -1.0
checkpoint_every: 1
