# A smoke run of the "beyond" stage in about a minute.
robots:
  - {name: medium, coxa: [0.075, 0.075, 0.075, 0.075, 0.075, 0.075],
     femur: [0.025, 0.025, 0.025, 0.025, 0.025, 0.025],
     tibia: [0.18, 0.18, 0.18, 0.18, 0.18, 0.18]}
heights: [0.025]
damaged:
  - {name: normal_LF_lifted, base: normal, faults: ["LF.femur:locked:0.7"]}
damaged_heights: [0.0]
rollouts: 2
width: 2
seed: 2000000
efficiency_budget: 4
efficiency_rollouts: 1
ga: {population: 4, generations: 1, offspring: 2, tournament: 2, rollouts: 1}
bootstrap_resamples: 200
fresh_rollouts: 2
screen: {proposals: 3, screen_rollouts: 1, keep: 2}
