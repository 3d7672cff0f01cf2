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
library_file: ${hydra:runtime.cwd}/dcgait/data/library.json
random_candidates: 64
rollouts: 8
seed: 1000000
