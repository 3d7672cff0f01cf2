# The paper's verification: the factor graph's 8 beams, 8 rollouts each (64), the best median
# chosen. dcgait infer search=paper
width: 8
retrieved: 0
proposals: 8
screen_rollouts: 2     # unused: proposals = width rolls every beam out `rollouts` times
keep: 4
rollouts: 8
incumbent: false
challenge: median     # with an incumbent only
seed: 1000000
