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
  screen:
    candidates: 16
    screen_rollouts: 2
    keep: 4
  split_seed: 0
  lacking_heights:
  - 0.015
  - 0.025
  - 0.035
  - 0.045
  held_out_contexts: null
  baselines: true
  fresh_rollouts: 12
beyond:
  robots:
  - name: medium
    coxa:
    - 0.075
    - 0.075
    - 0.075
    - 0.075
    - 0.075
    - 0.075
    femur:
    - 0.025
    - 0.025
    - 0.025
    - 0.025
    - 0.025
    - 0.025
    tibia:
    - 0.18
    - 0.18
    - 0.18
    - 0.18
    - 0.18
    - 0.18
  - name: unseen_pairs
    coxa:
    - 0.0805
    - 0.0975
    - 0.0973
    - 0.0805
    - 0.0975
    - 0.0973
    femur:
    - 0.0223
    - 0.0224
    - 0.0282
    - 0.0223
    - 0.0224
    - 0.0282
    tibia:
    - 0.2167
    - 0.1454
    - 0.2067
    - 0.2167
    - 0.1454
    - 0.2067
  - name: unseen_sides
    coxa:
    - 0.0602
    - 0.0602
    - 0.0602
    - 0.0623
    - 0.0623
    - 0.0623
    femur:
    - 0.021
    - 0.021
    - 0.021
    - 0.0192
    - 0.0192
    - 0.0192
    tibia:
    - 0.198
    - 0.198
    - 0.198
    - 0.1377
    - 0.1377
    - 0.1377
  - name: unseen_free
    coxa:
    - 0.0512
    - 0.0994
    - 0.0757
    - 0.0885
    - 0.0565
    - 0.0726
    femur:
    - 0.0206
    - 0.0209
    - 0.0202
    - 0.0276
    - 0.0257
    - 0.0294
    tibia:
    - 0.2301
    - 0.231
    - 0.1392
    - 0.1737
    - 0.1541
    - 0.1888
  heights:
  - 0.005
  - 0.025
  - 0.045
  damaged:
  - name: normal_LM_femur_locked
    base: normal
    faults:
    - LM.femur:locked:0.0
  - name: normal_LF_lifted
    base: normal
    faults:
    - LF.femur:locked:0.7
  - name: tall_RB_tibia_locked
    base: tall
    faults:
    - RB.tibia:locked:-0.4
  - name: tall_RM_coxa_weak
    base: tall
    faults:
    - RM.coxa:torque:0.02
  damaged_heights:
  - 0.0
  - 0.03
  rollouts: 8
  candidates: 8
  seed: 2000000
  efficiency_budget: 32
  efficiency_rollouts: 2
  ga:
    population: 20
    generations: 6
    offspring: 10
    tournament: 3
    mutation_rate: 0.15
    mutation_scale: 0.1
    include_tripod: true
    rollouts: 2
    reevaluate: 3
    reselect: 3
    reselect_rollouts: 6
  bootstrap_resamples: 2000
  fresh_rollouts: 12
  adapt:
    candidates: 16
    screen_rollouts: 2
    keep: 4
sim:
  duration: 3.5
  startup: 1.0
  settle: 0.25
  control_hz: 120
  cpg_substeps: 2
  physics_hz: 240
  solver_iterations: 20
  position_gain: 0.5
cpg:
  omega: 3.708
  gamma: 4.0
  lam: 4.0
  saturation: 2.0
  'n': 4
  cx: 0.0
  cy: 0.0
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
  context_l2: null
  true_class_weight: 1.0
  tol: 0.0001
  patience: 3
  grad_tol: 1.0e-06
  dtype: float32
  log_every: 10
  histogram_every: 25
library:
  path: ${oc.env:DCGAIT_LIBRARY,${data:library.json}}
  checkpoint_dir: ${hydra:runtime.cwd}/checkpoints/library
  behavior: walk
  only_robot: null
  only_height: null
  shards: 1
  shard: 0
  entries:
  - robot: normal
    heights:
    - 0.0
    - 0.01
    - 0.02
    - 0.03
    - 0.04
    - 0.05
    seeds:
    - 0
    - 1
  - robot: normal
    heights:
    - 0.05
    seeds:
    - 2
  - robot: tall
    heights:
    - 0.0
    - 0.01
    - 0.02
    - 0.03
    - 0.04
    - 0.05
    seeds:
    - 0
  - robot: tall
    heights:
    - 0.05
    seeds:
    - 1
  - robot: tall_short_middle
    heights:
    - 0.0
    - 0.01
    - 0.02
    - 0.03
    - 0.05
    seeds:
    - 0
  - robot: normal_long_middle
    heights:
    - 0.0
    seeds:
    - 0
  - robot: asymmetric
    heights:
    - 0.0
    seeds:
    - 0
checkpoint: ${data:model.pt}
cache: ${hydra:runtime.cwd}/checkpoints/experiment_ga_cache.json
stages:
- paper
expanded_library_files:
- ${data:library_expanded.json}
- ${data:library_adapted.json}
expanded_checkpoint: null
