# @package _global_
# The expanded library: 150 examples over sampled robots, 40 of them with a failed
# joint, beside the paper's 27 (conf/library/paper.yaml). Build it with
#   dcgait build-library library=expanded            # evaluator=pool, ~1 h on 2 cores
#   dcgait build-library library=expanded evaluator=ray evaluator.address=auto
# The plan is drawn from `library.sampled.seed`, so every machine draws the same robots; see
# the README for a Hydra submitit sweep (one job per robot).
defaults:
  - override /ga: expanded
library:
  file: library_expanded.json
  path: ${oc.env:DCGAIT_EXPANDED_LIBRARY,${data:library_expanded.json}}
  checkpoint_dir: ${hydra:runtime.cwd}/checkpoints/library_expanded
  behavior: walk
  honest_rollouts: 8   # then each entry's reward: its median on 8 seeds no choice saw (0: off)
  only_robot: null
  only_height: null
  shards: 1              # as in conf/library/paper.yaml: one cluster job per shard
  shard: 0
  entries: []            # preset robots, as in conf/library/paper.yaml (none here)
  sampled:               # dcgait.plans.sampled_plan
    seed: 9
    robots: 55           # intact robots, leg lengths drawn per link within `ranges`
    heights_per_robot: 2 # distinct heights from `heights` for each
    damaged: 40          # robots with one failed joint, one height each
    heights: [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    # per link, the range of the paper's robots (normal .. tall), metres
    ranges: {coxa: [0.05, 0.1], femur: [0.0191, 0.03], tibia: [0.1206, 0.24]}
    # how the six legs share lengths, drawn in turn: all equal, mirrored front/middle/back
    # pairs, one set per side (asymmetric), every leg its own
    symmetries: [symmetric, pairs, sides, free]
    # a damaged robot is a preset (half of them) or a fresh sample, with one fault: locked
    # (with probability `locked`) at an angle drawn from the joint's range below, or weak.
    # Weak means a few percent: a joint needs ~0.2 N m of its 3 N m in stance, so fractions
    # above ~0.08 walk like the intact robot (tests/test_damage.py measures the tracking).
    damaged_presets: [normal, tall]
    locked: 0.5
    locked_range: {coxa: [-0.6, 0.6], femur: [-0.3, 0.8], tibia: [-0.6, 0.8]}
    torque_range: [0.01, 0.06]
