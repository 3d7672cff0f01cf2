# dcgait render: a filmstrip and the limit cycles of one gait, headless (TinyRenderer).
#   dcgait render source=outputs/.../beams.json          # its chosen beam
#   dcgait render source=outputs/.../beams.json beam=3
#   dcgait render source=normal_h0.050_s0                # a library entry
#   dcgait render source=repertoire:normal:12 'damage=[RB:missing]'  # an elite, a leg lost
defaults:
  - sim: default
  - cpg: default
  - terrain: flat
  - library: paper     # library.path: the library file (as for train and build-library)
  - override hydra/job_logging: dcgait
  - _self_
source: normal_h0.050_s0
beam: null             # beams.json: which beam (null: the chosen one)
# Faults inflicted on the source's robot, as for dcgait adapt: <leg>:missing,
# <leg>.<link>:short:<factor>, <leg>.<joint>:passive, <leg>.<joint>:locked:<rad>
damage: []
seed: 1000000
frames: 6              # filmstrip frames
gif: true              # also gait.gif, the whole rollout
fps: 15                # its frames per second of simulated time
