# dcgait urdf: render urdf/<robot.name>.urdf; `+all=true` renders every preset.
defaults:
  - robot: normal
  - override hydra/job_logging: dcgait
  - _self_
