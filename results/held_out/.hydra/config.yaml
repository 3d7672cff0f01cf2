features:
  levels: 21
  value:
    equal:
    - 0
    - 1
    - 2
    - 3
    - 4
    - 5
    - 6
    - 7
    - 8
    - 9
    - 10
    - 11
    - 12
    - 13
    - 14
    - 15
    - 16
    - 17
    - 18
    - 19
    - 20
    at_least:
    - 1
    - 2
    - 3
    - 4
    - 5
    - 6
    - 7
    - 8
    - 9
    - 10
    - 11
    - 12
    - 13
    - 14
    - 15
    - 16
    - 17
    - 18
    - 19
    - 20
    near:
    - 1
    - 2
    - 3
    - 4
    - 5
    - 6
    - 7
    - 8
    - 9
    - 10
    - 11
    - 12
    - 13
    - 14
    - 15
    - 16
    - 17
    - 18
    - 19
  context:
    behaviors:
    - walk
    obstacle_height:
    - 0.005
    - 0.01
    - 0.015
    - 0.02
    - 0.025
    - 0.03
    - 0.035
    - 0.04
    - 0.045
    - 0.05
    - 0.055
    leg:
      coxa:
      - 0.0625
      - 0.075
      - 0.0875
      femur:
      - 0.0218
      - 0.0245
      - 0.0273
      tibia:
      - 0.15
      - 0.18
      - 0.21
      reach:
      - 0.225
      - 0.26
      - 0.3
      - 0.335
      depth:
      - 0.15
      - 0.18
      - 0.21
      extent:
      - 0.12
      - 0.14
      - 0.16
      - 0.18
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
seed: 0
torch_threads: 1
extra_libraries: []
held_out: true
held_out_l2:
- 1.0e-05
- 0.0001
- 0.001
- 0.01
- 0.1
held_out_context_l2:
- null
- 0.001
- 0.003
- 0.01
- 0.03
split_seed: 0
