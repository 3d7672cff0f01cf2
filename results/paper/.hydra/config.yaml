experiment:
  robots:
  - normal
  - tall
  heights:
  - 0.0
  - 0.005
  - 0.01
  - 0.02
  - 0.03
  - 0.04
  - 0.05
  rollouts: 8
  candidates: 8
  seed: 1000000
  efficiency_heights:
  - 0.0
  - 0.02
  - 0.05
  efficiency_budget: 64
  efficiency_rollouts: 2
  generalization: true
  generalization_heights:
  - 0.0
  - 0.02
  - 0.05
  filmstrip_height: 0.05
  bootstrap_resamples: 2000
  ga: {}
sim:
  duration: 3.0
  settle: 0.25
  control_hz: 120
  cpg_substeps: 4
  physics_hz: 240
  solver_iterations: 20
  position_gain: 0.5
cpg:
  omega: 6.0
  gamma: 3.0
  lam: 0.2
  'n': 4
  cx: 0.0
  cy: 0.0
  min_axis: 0.5
terrain:
  obstacle_height: 0.0
  first_row: 0.2
  spacing: 0.25
  depth: 0.05
  width: 2.0
  rows: 8
  friction: 1.0
  friction_band: 0.2
  jitter: 0.02
  phase_noise: 0.2
evaluator:
  kind: pool
  workers: null
  chunk_size: 4
  recycle_after: 200
  max_retries: 3
train:
  optimizer: adam
  lr: 0.005
  momentum: 0.9
  batch_size: 0
  epochs: 1000
  l2: 0.0001
  true_class_weight: 1.0
  tol: 0.0001
  patience: 3
  dtype: float32
  log_every: 10
  histogram_every: 25
library_file: ${hydra:runtime.cwd}/dcgait/data/library.json
checkpoint: ${hydra:runtime.cwd}/dcgait/data/model.pt
cache: ${hydra:runtime.cwd}/checkpoints/experiment_ga_cache.json
