# dcgait damage-rollouts: a repertoire's gaits rolled out on every damaged robot of a damage
# set (dcgait.adapt.measure_damage), the data the adaptation's damage prior learns from.
defaults:
  - terrain: flat
  - sim: default
  - cpg: default
  - evaluator: pool
  - override hydra/job_logging: dcgait
  - _self_
preset: normal         # a robot of the damage set: its conditions are the damaged robots
set: field             # the damage set (dcgait/conf/damage_set/<name>.yaml, or a YAML file)
map: ${data:repertoire_${preset}.npz}  # the repertoire (any map file) rolled out
best: 80               # the map's best gaits by simulated reward...
per_leg: 14            # ...and per leg those of the better half that lean least on it
rollouts: 2            # per gait and condition (median)
seed: 73000000         # condition k's rollouts: seed + 1,000 k + r, the same for every gait
# The output (.npz), also the checkpoint: a rerun continues the conditions not yet done.
# Default: the user's folder, never the shipped dcgait/data unless the path names it.
path: ${oc.env:DCGAIT_HOME,${oc.env:HOME}/.dcgait}/damage_rollouts_${preset}.npz
