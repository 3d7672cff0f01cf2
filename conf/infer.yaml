# scripts/infer.py: infer gaits for a robot and terrain from the trained factor graph.
#   python scripts/infer.py robot=tall terrain.obstacle_height=0.03
#   python scripts/infer.py 'robot.tibia=[0.2,0.2,0.2,0.2,0.2,0.2]' robot.name=mine
defaults:
  - robot: normal
  - terrain: flat
  - sim: default
  - cpg: default
  - evaluator: pool
  - search: default
  - _self_
checkpoint: ${hydra:runtime.cwd}/dcgait/data/model.pt
behavior: walk
