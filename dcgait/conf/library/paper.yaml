# The paper's composition (Sec. IV): 27 examples = 13 normal + 7 tall + 5 tall_short_middle
# + 1 normal_long_middle + 1 asymmetric, over obstacle heights 0-0.05 m in 0.01 m steps.
# Each entry is one GA run; `seeds` lists the GA seeds run at each height.
file: library.json   # its name, in dcgait/data and where dcgait build-library writes
path: ${oc.env:DCGAIT_LIBRARY,${data:library.json}}
checkpoint_dir: ${hydra:runtime.cwd}/checkpoints/library
behavior: walk
honest_rollouts: 8     # then each entry's reward: its median on 8 seeds no choice saw (0: off)
only_robot: null     # build only this robot's entries (multirun: one job per robot)
only_height: null    # ... and only this height
shards: 1            # split the plan into this many parts (cluster jobs) ...
shard: 0             # ... and build this one: entries shard, shard + shards, ...
entries:
  # normal: 6 heights x GA seeds {0, 1} = 12, plus a third run at 0.05 m = 13
  - {robot: normal, heights: [0.0, 0.01, 0.02, 0.03, 0.04, 0.05], seeds: [0, 1]}
  - {robot: normal, heights: [0.05], seeds: [2]}
  # tall: 6 heights x seed 0, plus a second run at 0.05 m = 7
  - {robot: tall, heights: [0.0, 0.01, 0.02, 0.03, 0.04, 0.05], seeds: [0]}
  - {robot: tall, heights: [0.05], seeds: [1]}
  # tall_short_middle: 5 heights x seed 0 = 5
  - {robot: tall_short_middle, heights: [0.0, 0.01, 0.02, 0.03, 0.05], seeds: [0]}
  - {robot: normal_long_middle, heights: [0.0], seeds: [0]}
  - {robot: asymmetric, heights: [0.0], seeds: [0]}
