# A smoke run of every stage of `dcgait reproduce` in a few minutes (beyond=quick with it).
defaults:
  - override /beyond@_global_.beyond: quick
robots: [normal]
heights: [0.0, 0.05]
rollouts: 2
width: 2
seed: 1000000
efficiency_heights: [0.05]
efficiency_budget: 4
efficiency_rollouts: 1
generalization: false
generalization_heights: [0.0]
filmstrip_height: 0.05
bootstrap_resamples: 200
# the GA for heights the library lacks, over the library's settings: its resampling and
# re-selection must fit a population of 4
ga: {population: 4, generations: 1, offspring: 2, tournament: 2, rollouts: 1, reevaluate: 2,
     reselect: 2, reselect_rollouts: 2}
screen: {proposals: 3, screen_rollouts: 1, keep: 2}
split_seed: 0             # which held-out contexts choose the model variant (validation), which judge it (test)
lacking_heights: [0.025]   # the heights stage: Figs. 5-6 where the library has no example
held_out_contexts: 1
baselines: true
fresh_rollouts: null
transfer_height_scales: [0.01]
transfer_length_scales: [0.05]
top_gaits: [1, 2]
transfer_rollouts: 1
