# scripts/damage_ga.py: the GA from scratch (the library's budget) on damaged robots, its gait
# judged on the adaptation study's fresh seeds; writes ga/ (checkpoints, resumable),
# report.json, report.md and provenance.json to `out`.
defaults:
  - sim: default
  - cpg: default
  - evaluator: pool
  - ga: default
  - override hydra/job_logging: dcgait
  - _self_
damage_set: field
# <preset>_<condition> of the damage set: one leg lost at each place along the body, and the
# two middle legs, on both robots
cells: [normal_LF_missing, normal_LM_missing, normal_LB_missing, normal_LM_RM_missing,
        tall_LF_missing, tall_LM_missing, tall_LB_missing, tall_LM_RM_missing]
ga_seed: 6000          # the cell's GA seed: this + its place in `cells`
fresh_rollouts: 12     # the adaptation study's fresh_rollouts ...
fresh_seed: 100000000  # ... and its fresh seeds (conf/adapt_study.yaml: study.seed + 9,000,000)
study_checkpoint: ${hydra:runtime.cwd}/results/adapt/checkpoint.json  # its intact references
out: ${hydra:runtime.cwd}/results/damage_ga
report_only: false     # rewrite report.md from report.json and provenance.json
