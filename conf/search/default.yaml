# Online inference (scripts/infer.py): beam search over the factor graph, verified by rollouts.
width: 8               # beam width: candidate parameter sets (the paper: 8)
rollouts: 8            # seeded rollouts per beam (the paper: 8); the best median is chosen
seed: 1000000          # first rollout seed; GA runs train on seeds below 1,000,000
candidates: 8          # proposals: the `width` beams, then draws from the model's distributions
screen_rollouts: 2     # with candidates > width: first-round rollouts of every proposal ...
keep: 4                # ... and how many of them go on to the `rollouts` above
