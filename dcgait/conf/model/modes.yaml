# The gait-mode model (dcgait.gait_modes): one mode per library gait, a log-linear factor of
# the context over modes, per-parameter factors around each mode's levels; its beams are
# whole gaits. model=paper: the paper's factor graph (per-parameter factors alone).
kind: modes
spread: 10.0         # per-parameter cost per level away from a mode's own: at 10 the 8 beams are 8 whole gaits
temperature: 0.05    # of the reward-weighted target over one context's gaits (reward units)
similarity: 0.0      # weight of minus the Hamming distance to a mode's own context (retrieval's)
l2: 0.001            # penalty on the learned context weights
lr: 0.05             # Adam, full batch
epochs: 400
seed: 0
