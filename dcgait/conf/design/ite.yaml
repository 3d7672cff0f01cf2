# @package adapt
# Intelligent Trial and Error (Cully et al., 2015) as the studies' ite arm runs it: the map's
# simulated rewards as the prior mean over duty factors, UCB, no refinement, stop once the
# recommended gait's posterior mean is 0.9 x the highest prediction (the noise is our
# rollouts', 0.3, not IT&E's 0.001).
prior: ite
trials: 16
rollouts: 1
first: prior
recommend: mean
hold: 0.0
local_weight: 0.0
refine: 0
stop_ratio: 0.9
