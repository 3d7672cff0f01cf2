# @package adapt
# The unseen-robot study's design (results/adapt_transfer/report.md, chosen on its validation
# robots, design learned_library_x1_start_lcb_hold1): the learned reward model over the map's
# gaits and the nearest contexts' library gaits; the first trial is the nearest library gait,
# which stays recommended until a gait's lower confidence bound is ahead of it by one SD of
# their difference; 16 trials of 1 rollout, that study's 16 trials.
prior: learned_library
trials: 16
rollouts: 1
first: start
recommend: lcb
hold: 1.0
local_weight: 0.25
refine: 256
stop_ratio: null
