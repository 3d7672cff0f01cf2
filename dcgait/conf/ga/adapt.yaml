# The warm-started GA of the damage adaptation library (conf/library/adapted.yaml): the same
# operators as conf/ga/default.yaml, started from the intact robot's gait and 9 mutants of
# it instead of a uniform population, with the resampled fitness of conf/ga/default.yaml on a
# small budget (40 candidates, 2 rollouts per step, the 2 fittest re-rolled each step: ~100
# rollouts) — a local search from a gait that already walks.
population: 10
generations: 4
offspring: 5
tournament: 3
mutation_rate: 0.15
mutation_scale: 0.1
include_tripod: false   # the warm start replaces the uniform population and the tripod
rollouts: 2
reevaluate: 2
