# Steady-state GA (dcgait.ga.GAConfig); a generation is `population` evaluations.
population: 50
generations: 10
offspring: 25          # children bred and evaluated per steady-state step (divides population)
tournament: 3          # tournament size of parent selection
mutation_rate: 0.15    # per-gene probability of Gaussian mutation
mutation_scale: 0.1    # mutation std as a fraction of the parameter's range
include_tripod: true   # seed the initial population with dcgait.cpg.tripod_params()
rollouts: 2            # fitness = median reward over this many seeded rollouts
