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
library:
  file: library.json
  path: ${oc.env:DCGAIT_LIBRARY,${data:library.json}}
  checkpoint_dir: ${hydra:runtime.cwd}/checkpoints/library
  behavior: walk
  honest_rollouts: 8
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
source: repertoire:normal:34
beam: null
damage:
- LB:missing
seed: 1000000
frames: 6
gif: true
fps: 15
