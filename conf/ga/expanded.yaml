# The steady-state GA of the expanded library (conf/library/expanded.yaml): the same
# algorithm and operators as conf/ga/default.yaml on a quarter of its budget — 140
# candidates x 2 rollouts = 280 rollouts per example instead of 1,100 — so that 150
# examples build in about an hour on 2 cores instead of four.
population: 20
generations: 6
offspring: 10
tournament: 3
mutation_rate: 0.15
mutation_scale: 0.1
include_tripod: true
rollouts: 2
