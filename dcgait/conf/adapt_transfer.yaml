# dcgait adapt-transfer: the adaptation study (dcgait.studies.adapt_transfer) on robots no
# library holds and on heights the library lacks, each cell's reference the GA from scratch;
# writes checkpoint.json (resumable), ga/ (the references' GA checkpoints), rollouts.csv,
# report.md, adapt.png, provenance.json to `out`.
#   dcgait adapt-transfer                                   # the committed run
#   dcgait adapt-transfer part=1/2 out=/tmp/b               # every second cell, in parallel
#   dcgait adapt-transfer 'merge=[/tmp/b]' report_only=true # join its work, rewrite the report
defaults:
  - sim: default
  - cpg: default
  - evaluator: serial  # one core per process: run `part`s side by side for more
  - library: paper
  - features: expanded # retrieval's context distance
  - ga: default        # the reference: the GA from scratch with the library's budget
  - override hydra/job_logging: dcgait
  - _self_
cells: transfer
behavior: walk
libraries: ["${library.path}", "${data:library_expanded.json}", "${data:library_adapted.json}"]
# The presets' MAP-Elites maps: an unseen robot uses the one of the preset nearest to it.
repertoires:
  normal: ${data:repertoire_normal.npz}
  tall: ${data:repertoire_tall.npz}
damage_rollouts: {}
out: ${hydra:runtime.cwd}/results/adapt_transfer
report_only: false     # rewrite the report from the checkpoint, no rollouts
part: null             # i/n: only the cells of index i modulo n (each part its own out)
merge: []              # outs of other parts, joined into this one's checkpoint first
note: ""
study:
  robots: [normal, tall]
  unseen_robots: 8     # drawn as the expanded library's robots are (conf/library/expanded.yaml)
  unseen_seed: 20261222
  heights: [0.0, 0.03]
  ranges: {coxa: [0.05, 0.1], femur: [0.0191, 0.03], tibia: [0.1206, 0.24]}
  symmetries: [symmetric, pairs, sides, free]
  new_heights: {}      # e.g. {normal: [0.015]}: a preset at a height its library lacks
  # dcgait's design is chosen on the cells of more robots, drawn so with their own seed
  # (v00, ...; after every test cell); they run its designs only, with no GA reference
  validation_robots: 3
  validation_seed: 20261224
  ga: ${ga}
  ga_seed: 5000
  arms: [dcgait, ite, retrieval, random, cma, nearest, paper]
  # dcgait's designs (conf/adapt_study.yaml says what each key does); first: start tries the
  # nearest library gait first and recommends it until a trial says otherwise
  designs:
    learned_x2: {prior: learned, rollouts: 2}
    learned_x2_start: {prior: learned, rollouts: 2, first: start}
    learned_x2_start_lcb: {prior: learned, rollouts: 2, first: start, recommend: lcb}
    # the learned model over the map's gaits and the nearest library contexts' gaits
    learned_library_x2_start_lcb: {prior: learned_library, rollouts: 2, first: start,
                                   recommend: lcb}
    # and the start gait held until a challenger is ahead of it by half or one SD
    learned_library_x2_start_lcb_hold05: {prior: learned_library, rollouts: 2, first: start,
                                          recommend: lcb, hold: 0.5}
    learned_library_x2_start_lcb_hold1: {prior: learned_library, rollouts: 2, first: start,
                                         recommend: lcb, hold: 1.0}
    # the same held start with one rollout a trial (twice the gaits tried), or with the
    # posterior mean as the rule (a gait tried once is not marked down by its SD)
    learned_library_x1_start_lcb_hold1: {prior: learned_library, rollouts: 1, first: start,
                                         recommend: lcb, hold: 1.0}
    learned_library_x2_start_hold1: {prior: learned_library, rollouts: 2, first: start,
                                     hold: 1.0}
  # without validation robots (study.validation_robots=0): dcgait's design (null: the first)
  fixed_design: null
  trials: 16
  checkpoints: [1, 2, 4, 8, 16]
  runs: 5
  fresh_rollouts: 12
  seed: 92000000       # trials: seed + 100,000 cell + 10,000 arm + 1,000 run + j
  noise_sd: 0.3
  kappa: 0.05
  local_weight: 0.25
  refine: 256
  refine_sd: 0.05
  ite_stop_ratio: 0.9
  retrieved: 8
  cma_sigma: 0.2
