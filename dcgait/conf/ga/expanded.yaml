# The steady-state GA of the expanded library (conf/library/expanded.yaml): the same
# algorithm, operators and resampled fitness as conf/ga/default.yaml on a sixth of its budget
# (120 candidates; 2 rollouts per step, the 3 fittest re-rolled each step; the gait kept is
# the best of 3 on 6 fresh seeds: ~320 rollouts per example instead of ~1,800), so that 150
# examples build in about an hour on 2 cores. The tripod seeds the first population: on this
# budget it is the GA's head start, and the library's unseen robots are not the paper's.
population: 20
generations: 6
offspring: 10
tournament: 3
mutation_rate: 0.15
mutation_scale: 0.1
include_tripod: true
rollouts: 2
reevaluate: 3
reselect: 3
reselect_rollouts: 6
