# scripts/repertoire_report.py: a built repertoire's figure, its build's numbers, and (judge:
# true) its gaits judged on fresh rollouts beside the library's best flat-ground gait.
defaults:
  - robot: normal
  - terrain: flat
  - sim: default
  - cpg: default
  - evaluator: pool
  - override hydra/job_logging: dcgait
  - _self_
path: ${data:repertoire_${robot.name}.npz}
library: ${data:library.json}
out: ${hydra:runtime.cwd}/results/repertoire
judge: true
choose_from: 8        # the best elite: the top 8 by build reward, re-rolled on 8 choice seeds
choice_rollouts: 8
fresh_rollouts: 12    # then it and the library's gait on the same 12 fresh seeds (paired)
walk_candidates: 300  # elites of the highest build reward rolled out to count walkers ...
walk_rollouts: 3      # ... on 3 fresh seeds each; a walker's median y_dist >= walk_distance
walk_distance: 0.2
