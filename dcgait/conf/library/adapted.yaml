# @package _global_
# The damage adaptation library: the paper's normal and tall robots, each with one
# failed joint, 10 draws per obstacle height = 120 examples, each learned by a GA that starts
# from the intact robot's gait at that height (the best of the paper's library there) and
# confirmed on fresh rollouts against it (the better of the two is kept). It
# teaches the factor graph how a failed joint moves a good gait, which the 40 from-scratch
# damaged robots of conf/library/expanded.yaml are too few and too weak to show. Build it with
#   dcgait build-library library=adapted             # evaluator=pool, ~20 min on 2 cores
# (library.shards / library.shard and evaluator=ray as for conf/library/expanded.yaml).
defaults:
  - override /ga: adapt
library:
  file: library_adapted.json
  path: ${oc.env:DCGAIT_ADAPTED_LIBRARY,${data:library_adapted.json}}
  checkpoint_dir: ${hydra:runtime.cwd}/checkpoints/library_adapted
  behavior: walk
  honest_rollouts: 8   # then each entry's reward: its median on 8 seeds no choice saw (0: off)
  only_robot: null
  only_height: null
  shards: 1
  shard: 0
  entries: []
  adapted_from: ${data:library.json}   # the intact gaits
  # after the GA, roll its best and the intact gait out again on this many fresh seeds and
  # keep the better (dcgait.plans.learn_example): half the GA's gains on 2 rollouts are luck
  confirm_rollouts: 8
  adapted:               # dcgait.plans.adapted_plan
    seed: 11
    presets: [normal, tall]
    heights: [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    faults_per_cell: 10
    first_seed: 1000     # GA seeds 1000.. (rollout seeds 100000..), apart from other runs
    # the fault distribution of conf/library/expanded.yaml
    locked: 0.5
    locked_range: {coxa: [-0.6, 0.6], femur: [-0.3, 0.8], tibia: [-0.6, 0.8]}
    torque_range: [0.01, 0.06]
