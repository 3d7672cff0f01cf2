# dcgait adapt: few-trial adaptation of a gait on one robot and terrain (dcgait.adapt).
#   dcgait adapt robot=normal 'damage=[LM:missing]'          # the damage study's design
#   dcgait adapt 'robot.tibia=[0.2,0.2,0.2,0.2,0.2,0.2]' design=unseen  # the unseen-robot study's
#   dcgait adapt 'damage=[LF:missing,LM:missing]' design=ite  # Intelligent Trial and Error
#   dcgait adapt robot=tall 'damage=[RM.tibia:short:0.5]' adapt.prior=retrieval
defaults:
  - robot: normal
  - terrain: flat
  - sim: default
  - cpg: default
  - evaluator: pool
  - library: paper     # library.path: the first of adapt.libraries
  - features: expanded # the context distance of the retrieval prior (with damage features)
  - _self_
  # The design: the settings of adapt below that a study chose (conf/design/*.yaml) —
  # damage (the damage study's), unseen (the unseen-robot study's), ite (IT&E, faithfully).
  - design: damage
  - override hydra/job_logging: dcgait
# Faults, as for infer: <leg>:missing, <leg>.<link>:short:<factor>, <leg>.<joint>:passive,
# <leg>.<joint>:locked:<rad>, <leg>.<joint>:torque:<fraction>; e.g. 'damage=[LM:missing]'.
damage: []
behavior: walk
render: false   # also recovery.png (the first trial's gait beside the chosen one) and gait.gif
# Rollout seeds: trial t's rollouts seed + rollouts * t + j; the fallback map's seed + 500000 + j;
# the chosen gait's judgement on fresh rollouts seed + 900000 + i (apart from the GA's, the
# studies' and the repertoire's ranges).
seed: 90000000
# The generic settings; the design (above) overrides some of them, and so may the command line.
adapt:
  prior: ite           # ite (a map of gaits, IT&E) | retrieval (nearest library gaits) | learned
                       # (a GP reward model of (gait, context) over the map's gaits) |
                       # learned_library (the same over the map's and the retrieved gaits)
  trials: 16           # the trial budget: gaits tried, each on `rollouts` rollouts
  rollouts: 1          # per trial, each on its own seed; the trial's reward is their mean
  first: prior         # prior: the first trial is the prior's pick | start: the library gait
                       # of the context nearest to the intact robot (the studies' start gait)
  # The map (IT&E's prior, the learned priors' candidates): a file with params, descriptors
  # and rewards (a repertoire .npz, or a map.json from map_cache). null: the first of
  # `repertoires` that exists (the robot's own), else the map of the preset in
  # `preset_repertoires` nearest to the robot by link lengths (as the unseen-robot study
  # does), else the library gaits of `libraries` rolled out map_rollouts times each on the
  # intact robot (cached in map_cache). The run says which in one line.
  map: null
  repertoires:
    - ${oc.env:DCGAIT_HOME,${oc.env:HOME}/.dcgait}/repertoire_${robot.name}.npz  # dcgait build-repertoire
  preset_repertoires:  # shipped
    normal: ${data:repertoire_normal.npz}
    tall: ${data:repertoire_tall.npz}
  map_rollouts: 2
  map_cache: ${oc.env:DCGAIT_HOME,${oc.env:HOME}/.dcgait}/adapt_maps
  libraries: ["${library.path}", "${data:library_expanded.json}", "${data:library_adapted.json}"]
  retrieved: 8         # retrieval: the gaits of this many nearest contexts
  acquisition: ucb     # ucb (IT&E's) | qlognei (qLogNoisyExpectedImprovement, ~30x slower)
  recommend: mean      # the tried gait of the highest posterior mean | lcb: mean - SD
  hold: 0.0            # > 0: the first trial's gait stays recommended until the rule's pick is ahead by hold SDs
  # ite/learned with legs missing: each map gait's prediction lowered by unload x the best
  # prediction x its duty factor on the lost legs (dcgait.adapt.UnloadedPrior; 0: not)
  unload: 0.0
  kappa: 0.05          # UCB's weight on the posterior SD (IT&E: 0.05)
  noise_sd: 0.3        # SD of one rollout's reward (the loop's noise: noise_sd / sqrt(rollouts))
  local_weight: 0.25   # share of a gait's residual its parameters explain (0: IT&E, no refinement)
  local_lengthscale: 0.5
  refine: 256          # perturbations of the recommended gait added to the candidates per trial
  refine_sd: 0.05      # their SD per parameter, a fraction of its range
  stop_ratio: 0.9      # stop once the recommended gait's posterior mean is 0.9 x the highest; null: never
  fresh_rollouts: 8    # the chosen gait judged on this many rollouts no trial used (0: off)
