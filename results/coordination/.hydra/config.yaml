cpg:
  omega: 3.708
  gamma: 4.0
  lam: 4.0
  saturation: 2.0
  'n': 4
  cx: 0.0
  cy: 0.0
sim:
  duration: 3.5
  startup: 1.0
  settle: 0.25
  control_hz: 120
  cpg_substeps: 2
  physics_hz: 240
  solver_iterations: 20
  position_gain: 0.5
seeds: 64
first_seed: 0
seconds: 2.0
tolerance: 0.3
