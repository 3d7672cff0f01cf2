# The paper's factor graph: per-parameter log-linear factors (dcgait.factor_graph), trained
# by the `train` group; its beams combine levels parameter by parameter.
kind: paper
