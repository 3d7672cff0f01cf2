# Online inference (scripts/infer.py): beam search over the factor graph, verified by rollouts.
width: 8               # beam width: candidate parameter sets (the paper: 8)
rollouts: 8            # seeded rollouts per beam (the paper: 8); the best median is chosen
seed: 1000000          # first rollout seed; GA runs train on seeds below 1,000,000
