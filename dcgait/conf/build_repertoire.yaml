# dcgait build-repertoire: a MAP-Elites repertoire of gaits for one robot; resumable.
defaults:
  - robot: normal
  - terrain: flat
  - sim: default
  - cpg: default
  - evaluator: pool
  - repertoire: default
  - override hydra/job_logging: dcgait
  - _self_
# The repertoire file (.npz). Default: the user's folder, never the shipped dcgait/data
# unless the path names it (e.g. path='${data:repertoire_normal.npz}').
path: ${oc.env:DCGAIT_HOME,${oc.env:HOME}/.dcgait}/repertoire_${robot.name}.npz
# Checkpoint and TensorBoard logs of the build (resumed from when present).
checkpoint: ${path}.checkpoint.npz
log_dir: ${path}.tensorboard
