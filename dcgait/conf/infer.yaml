# dcgait infer: gaits for a robot and terrain from the trained factor graph and the
# library (conf/search/: default = beams + nearest library gaits, paper = the paper's beams).
#   dcgait infer robot=tall terrain.obstacle_height=0.03
#   dcgait infer 'robot.tibia=[0.2,0.2,0.2,0.2,0.2,0.2]' robot.name=mine
#   dcgait infer 'damage=[LM.femur:locked:0.3]'
defaults:
  - robot: normal
  - terrain: flat
  - sim: default
  - cpg: default
  - evaluator: pool
  - search: default
  - model: modes       # the beams' model: modes (whole library gaits) | paper (the factor graph)
  - library: paper     # library.path: the gaits retrieval proposes (search.retrieved)
  - override hydra/job_logging: dcgait
  - _self_
# null: the shipped model of the `model` group (dcgait/data/modes.pt; model=paper or
# search=paper: dcgait/data/model.pt), or the expanded factor graph with damage features
# (~/.dcgait/model_expanded.pt, $DCGAIT_HOME, trained from the shipped libraries on first use) when
# `damage` is given.
checkpoint: null
# Failed joints: "<leg>.<joint>:locked:<rad>" or "<leg>.<joint>:torque:<fraction>", legs
# LF LM LB RF RM RB, joints coxa femur tibia, e.g. 'damage=[LM.femur:locked:0.3]'.
damage: []
behavior: walk
render: false          # also gait.gif: the chosen gait's first rollout, camera following the robot
