# @package adapt
# The damage study's design (results/adapt/report.md, chosen on its validation cells, design
# learned_x2): the learned reward model over the map's gaits, 2 rollouts a trial, the budget
# spent (no stopping rule); 8 trials of 2 rollouts are that study's 16 trials.
prior: learned
trials: 8
rollouts: 2
first: prior
recommend: mean
hold: 0.0
local_weight: 0.25
refine: 256
stop_ratio: null
