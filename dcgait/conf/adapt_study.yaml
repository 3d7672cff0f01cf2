# dcgait/jobs/adapt_study.py: the adaptation study (dcgait.studies.adapt) over the damage set;
# writes checkpoint.json (resumable), rollouts.csv, report.md, adapt.png, provenance.json to `out`.
#   python -m dcgait.jobs.adapt_study                                  # the committed run
#   python -m dcgait.jobs.adapt_study 'study.robots=[normal]' out=results/adapt_normal
defaults:
  - sim: default
  - cpg: default
  - evaluator: serial  # one core: other jobs share the machine
  - library: paper
  - features: expanded # retrieval's context distance (with damage features)
  - override hydra/job_logging: dcgait
  - _self_
behavior: walk
libraries: ["${library.path}", "${data:library_expanded.json}", "${data:library_adapted.json}"]
# The intact robots' MAP-Elites maps (the IT&E prior and the learned prior's candidates).
repertoires:
  normal: ${data:repertoire_normal.npz}
  tall: ${data:repertoire_tall.npz}
# The maps' gaits rolled out on the damage set's robots (dcgait damage-rollouts): the damage
# prior's data, where the files exist.
damage_rollouts:
  normal: ${data:damage_rollouts_normal.npz}
  tall: ${data:damage_rollouts_tall.npz}
# The maps' damage ceilings (scripts/repertoire_report.py), set beside the arms in the
# report where the files exist.
ceilings:
  normal: ${hydra:runtime.cwd}/results/repertoire/report_normal.json
  tall: ${hydra:runtime.cwd}/results/repertoire/report_tall.json
# The GA from scratch on damaged robots (scripts/damage_ga.py), set beside the arms where the
# file exists.
ga_ceilings: ${hydra:runtime.cwd}/results/damage_ga/report.json
out: ${hydra:runtime.cwd}/results/adapt
report_only: false     # rewrite the report from the checkpoint, no rollouts
part: null             # i/n: only the cells of index i modulo n (each part its own out)
merge: []              # outs of other parts, joined into this one's checkpoint first
note: ""               # recorded in provenance.json (e.g. which copy of the code ran the rollouts)
study:
  damage_set: field
  robots: [normal, tall]
  conditions: []       # only these conditions (empty: every one of the set)
  # Cells that choose dcgait's design (one single leg, two legs apart, a short tibia);
  # the rest are test cells, judged once.
  validation: [LM_missing, LF_LB_missing, RM_tibia_short]
  arms: [dcgait, ite, retrieval, random, cma, pre_damage, paper]
  # dcgait's designs, run on the validation cells: a prior, rollouts per trial, and
  # optionally its own noise_sd (a larger one trusts a trial less), kappa, local_weight
  # (0: no refinement around the recommended gait), unload (the weight of UnloadedPrior: a
  # map gait's prediction lowered by how much it stood on the lost legs; 0: none), first
  # (pre_damage: the first trial is the gait the robot walked with; start: that, and it is
  # the recommendation before any trial; prior: the prior's pick),
  # recommend (mean: the tried gait of the highest posterior mean; lcb: mean - SD), hold
  # (> 0: the first trial's gait stays recommended until the rule's pick is ahead of it by
  # hold SDs of their difference) and stride (the prior's gaits with every leg's horizontal
  # semi-axis a scaled by it)
  fixed_design: null   # without validation cells: dcgait's design (null: the first of designs)
  designs:
    learned_x2: {prior: learned, rollouts: 2}
    learned_x2_pre_lcb: {prior: learned, rollouts: 2, first: pre_damage, recommend: lcb}
    learned_x2_unload_pre: {prior: learned, rollouts: 2, unload: 1.0, first: pre_damage}
    learned_x2_unload_pre_lcb: {prior: learned, rollouts: 2, unload: 1.0, first: pre_damage,
                                recommend: lcb}
    ite_x2_unload_pre_lcb: {prior: ite, rollouts: 2, unload: 1.0, first: pre_damage,
                            recommend: lcb}
    damage_x2: {prior: damage, rollouts: 2}
    damage_x2_lcb: {prior: damage, rollouts: 2, recommend: lcb}
    damage_x1_lcb: {prior: damage, rollouts: 1, recommend: lcb}
    learned_x2_stride07: {prior: learned, rollouts: 2, stride: 0.7}
    learned_x2_stride05: {prior: learned, rollouts: 2, stride: 0.5}
    ite_x2_stride07: {prior: ite, rollouts: 2, stride: 0.7}
    # the learned model over the map's gaits and the nearest library contexts' gaits
    learned_library_x2: {prior: learned_library, rollouts: 2}
  trials: 16           # rollouts on the damaged robot per run
  checkpoints: [1, 2, 4, 8, 16]
  runs: 5              # independent runs of each arm per cell
  fresh_rollouts: 12   # judging each recommended gait, seeds seed + 9,000,000 + i
  reference_rollouts: 8  # choosing the intact reference, seeds seed + 8,000,000 + i
  seed: 91000000       # trials: seed + 100,000 cell + 10,000 arm + 1,000 run + j
  noise_sd: 0.3
  kappa: 0.05
  local_weight: 0.25
  refine: 256
  refine_sd: 0.05
  ite_stop_ratio: 0.9
  retrieved: 8
  cma_sigma: 0.2
