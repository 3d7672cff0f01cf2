# dcgait coordination: how fast each coupling pattern forms from random phases.
defaults:
  - cpg: default
  - sim: default
  - override hydra/job_logging: dcgait
  - _self_
seeds: 64          # random starts (the simulator's phase draws of seeds first_seed, ...)
first_seed: 0
seconds: 2.0       # how long to integrate
tolerance: 0.3     # a pattern has formed when every relative phase is within this (rad)
