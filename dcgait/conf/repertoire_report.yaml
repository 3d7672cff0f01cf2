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
# The damage ceiling (dcgait.studies.damage_ceiling): per condition of the damage set on this
# robot, the best of `candidates` elites for the damaged robot (by build reward and, where legs
# are missing, `unloaded_share` of them by the least load on those legs), screened, chosen on
# choice seeds, judged beside the pre-damage gait on fresh seeds. set: null skips it.
damage:
  set: field
  candidates: 200
  unloaded_share: 0.5
  screen_rollouts: 2
  choose_from: 8
  choice_rollouts: 8
  fresh_rollouts: 12
  checkpoint: ${hydra:runtime.cwd}/checkpoints/repertoire/damage_${robot.name}.json
