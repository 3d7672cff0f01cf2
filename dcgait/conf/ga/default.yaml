# Steady-state GA (dcgait.ga.GAConfig); a generation is `population` evaluations.
population: 50
generations: 10
offspring: 25          # children bred and evaluated per steady-state step (divides population)
tournament: 3          # tournament size of parent selection
mutation_rate: 0.15    # per-gene probability of Gaussian mutation
mutation_scale: 0.1    # mutation std as a fraction of the parameter's range
include_tripod: false  # put dcgait.cpg.tripod_params() into the first population (the paper's GA: off)
rollouts: 3            # rollouts per candidate and step (common to the step's candidates)
reevaluate: 5          # each step re-rolls the 5 fittest on its new seeds; fitness = median
                       # over all of a member's rollouts (0: every step on the same seeds)
shrink: true           # fitness = the posterior mean of a member's median (its cohort's prior,
                       # the pooled rollout noise): a lucky child is not taken at its word
reselect: 4            # the entry's gait: the best of the final population's 4 fittest ...
reselect_rollouts: 8   # ... by the median over this many seeds the GA never trained on
