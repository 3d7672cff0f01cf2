# Online inference (scripts/infer.py, dcgait.inference): the model's beams and the library's
# nearest gaits (retrieval), all judged by the same rollouts, so the answer is never worse
# than re-using the library: 16 proposals x 2 rollouts each, the 4 best x 8 more (64
# rollouts, the paper's budget); the best median over a finalist's 10 rollouts is chosen.
# The paper's method: search=paper. For a failed joint: search=adapt.
width: 8               # the model's beams (beam search over the factor graph)
retrieved: 8           # the library's nearest gaits (dcgait.features.nearest_examples)
candidates: 16         # all proposals: the beams, the library gaits, then draws from the model
screen_rollouts: 2     # with candidates > width: first-round rollouts of every proposal ...
keep: 4                # ... and how many of them go on to `rollouts` more
rollouts: 8            # rollouts per finalist (per beam when candidates = width)
seed: 1000000          # rollout seeds from dcgait.seeds.SeedPlan; GA runs use seeds below 1,000,000
