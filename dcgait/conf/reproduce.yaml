# dcgait reproduce: the paper's Figs. 5-6 and beyond, into the Hydra run directory.
defaults:
  - beyond: default    # before experiment: experiment=quick overrides it with beyond=quick
  - experiment: paper
  - sim: default
  - cpg: default
  - terrain: flat
  - evaluator: pool
  - train: default
  - library: paper     # library.path: the library file (as for train and build-library)
  - override hydra/job_logging: dcgait
  - _self_
checkpoint: ${data:model.pt}
# GA gaits for heights the library lacks are learned once and kept here (the file name gets
# the library file's digest, so another library never reuses them).
cache: ${hydra:runtime.cwd}/checkpoints/experiment_ga_cache.json
# Which parts to run: "paper" (Figs. 5-6 and the paper's open questions), "heights" (Figs.
# 5-6 at experiment.lacking_heights, into missing_heights/), "beyond" (the unseen robots,
# failed joints; needs the expanded library and model below), "ceiling" (every library gait
# on every held-out context: what choosing among the library's gaits can reach, into
# library_ceiling/).
stages: [paper, heights, beyond, ceiling]
# The stage "adapt" (not among the default stages: its committed run took about 2.5 hours on 2
# cores) runs the adaptation study of dcgait/conf/adapt_study.yaml into adapt/, with these
# overrides of that config, e.g. 'adapt_study=[study.runs=1,"study.conditions=[LM_missing]"]'.
adapt_study: []
# The stage "adapt_transfer" (not a default stage either: hours) runs the study on unseen
# robots of dcgait/conf/adapt_transfer.yaml into adapt_transfer/, with these overrides.
adapt_transfer: []
# the libraries the expanded model learns from besides the paper's (conf/train_expanded.yaml)
expanded_library_files:
  - ${data:library_expanded.json}
  - ${data:library_adapted.json}
# null: ~/.dcgait/model_expanded.pt ($DCGAIT_HOME), trained from the shipped libraries on first use
expanded_checkpoint: null
