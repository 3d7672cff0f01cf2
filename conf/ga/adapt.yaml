# The warm-started GA of the damage adaptation library (conf/library/adapted.yaml): the same
# operators as conf/ga/default.yaml, started from the intact robot's gait and 9 mutants of
# it instead of a uniform population, on a tenth of the paper's budget (50 candidates x 2
# rollouts = 100 rollouts) — a local search from a gait that already walks.
population: 10
generations: 4
offspring: 5
tournament: 3
mutation_rate: 0.15
mutation_scale: 0.1
include_tripod: false   # the warm start replaces the uniform population and the tripod
rollouts: 2
