# dcgait train: fit the factor graph to a behavior library; writes model.pt and
# TensorBoard events into the Hydra run directory (model=modes: the gait-mode model, modes.pt). The library file is `library.path`
# (conf/library/, the file dcgait build-library writes; env DCGAIT_LIBRARY overrides).
defaults:
  - features: paper
  - train: default
  - model: paper       # model=modes: dcgait.gait_modes, trained by conf/model/modes.yaml
  - library: paper
  - override hydra/job_logging: dcgait
  - _self_
seed: 0
# Intra-op threads (null = torch's default). Training is many small ops: on a busy 2-core
# machine 2 threads took 57 s for the paper-size library where 1 took 2.5 s
# (scripts/bench_train.py), because a descheduled second thread stalls every parallel op.
torch_threads: 1
# More library files whose examples join library.path's (e.g. the expanded library).
extra_libraries: []
# Also hold out each example, then each context, and compare the model's nearest-level
# accuracy with the most-common-level predictor's; then choose the penalties among
# held_out_l2 x held_out_context_l2 (null: train.l2; only values above the L2) on the
# validation contexts and judge them once on the test contexts (held_out.md).
held_out: false
held_out_l2: [1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1]
held_out_context_l2: [null, 1.0e-3, 3.0e-3, 1.0e-2, 3.0e-2]
split_seed: 0          # dcgait.baselines.split_contexts: which contexts validate, which test
