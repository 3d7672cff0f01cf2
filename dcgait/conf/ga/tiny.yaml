# A GA small enough for tests and smoke runs.
population: 4
generations: 2
offspring: 2
tournament: 2
mutation_rate: 0.2
mutation_scale: 0.1
include_tripod: true
rollouts: 1
reevaluate: 1
reselect: 2
reselect_rollouts: 2
