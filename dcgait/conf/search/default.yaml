# Online inference (dcgait infer, dcgait.inference): the model's beams and the library's
# nearest gaits (retrieval), judged by the same rollouts: 16 proposals x 2 rollouts each; the
# nearest library gait and the best other x 16 more (64 rollouts, the paper's budget). The
# other replaces the nearest library gait only with a higher median over those 16 rollouts,
# which did not select it (scripts/infer_study.py measures the answer against that gait).
# The paper's method: search=paper. For a failed joint: search=adapt.
width: 8               # the model's beams (beam search over the factor graph)
retrieved: 8           # the library's nearest gaits (dcgait.baselines.nearest_examples)
proposals: 16          # all of them: the beams, the library gaits, then draws from the model
screen_rollouts: 2     # with proposals > width: first-round rollouts of every proposal ...
keep: 2                # ... and how many of them go on to `rollouts` more
rollouts: 16           # rollouts per finalist (per beam when proposals = width)
incumbent: true        # the nearest library gait always goes on, and is compared on those alone
challenge: median      # how another replaces it: median (a higher median) | paired (and a one-sided
                       # Wilcoxon test of its paired differences on those seeds at 0.05)
seed: 1000000          # rollout seeds from dcgait.seeds.SeedPlan; GA runs use seeds below 1,000,000
