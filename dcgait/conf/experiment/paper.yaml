# The paper's protocol (Sec. IV): normal and tall robots, seven obstacle heights, 8 gaits
# per method (the beam width) and 8 seeded rollouts per gait; plus sample efficiency and
# generalization.
robots: [normal, tall]
heights: [0.0, 0.005, 0.01, 0.02, 0.03, 0.04, 0.05]
rollouts: 8
width: 8                 # the beams of the model; as many gaits from every other method
seed: 1000000            # evaluation seeds (GA runs train on seeds below 1,000,000)
efficiency_heights: [0.0, 0.02, 0.05]
efficiency_budget: 64    # candidates per method
efficiency_rollouts: 2   # rollouts per candidate
generalization: true
generalization_heights: [0.0, 0.02, 0.05]
filmstrip_height: 0.05
bootstrap_resamples: 2000
ga: {}                   # overrides of the library's GA settings for heights it lacks
# Beyond the paper: the same 64 rollouts on 16 screened proposals (dcgait.verify.screen):
# "graphical model, screened" (8 beams, 8 draws) and "random, screened" (16 uniform draws),
# 2 rollouts each, the 4 best on the 8 rollouts above. {} leaves only the paper's methods.
screen: {proposals: 16, screen_rollouts: 2, keep: 4}
split_seed: 0             # which held-out contexts choose the model variant (validation), which judge it (test)
lacking_heights: [0.015, 0.025, 0.035, 0.045]   # the heights stage: Figs. 5-6 where the library has no example
held_out_contexts: null    # leave-one-context-out over every library context (0: none)
baselines: true           # retrieval, context-free and the GA gait on the grid beside them
fresh_rollouts: 12        # rollouts of each kept gait on fresh seeds (null: rollouts); 12 lets Holm over 14 cells declare a win
# The transfer ranker (dcgait.transfer, the ceiling stage): every library gait rolled out in every
# library context on seeds of their own; a held-out context's gaits ranked by a softmax-weighted mean
# of their rewards in the other contexts. Every combination is tried, one chosen on validation contexts.
transfer_height_scales: [0.005, 0.01, 0.02]   # metres of obstacle height per unit of distance
transfer_length_scales: [0.05, 0.2]           # metres of summed link-length difference per unit
top_gaits: [1, 3, 8]                          # top gaits the protocol's rollouts choose among
transfer_rollouts: null                        # rollouts per gait and context (null: rollouts)
