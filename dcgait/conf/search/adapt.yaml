# Screened inference (dcgait.verify.screen), for robots with a failed joint: the paper's 64
# rollouts spent on 16 proposals (the 8 beams, then 8 draws from the model's per-parameter
# distributions) on 2 rollouts each, and the 4 best on 8 more; the best median over its 10
# rollouts is chosen. dcgait infer search=adapt 'damage=[LM.femur:locked:0.3]'
width: 8
retrieved: 0           # no library gaits: the draws instead
proposals: 16
screen_rollouts: 2
keep: 4
rollouts: 8
incumbent: false
challenge: median     # with an incumbent only
seed: 1000000
