# scripts/train.py: fit the factor graph to a behavior library; writes model.pt and
# TensorBoard events into the Hydra run directory. The library file is `library.path`
# (conf/library/, the file scripts/build_library.py writes; env DCGAIT_LIBRARY overrides).
defaults:
  - features: paper
  - train: default
  - library: paper
  - _self_
seed: 0
# Intra-op threads (null = torch's default). On a shared machine 1 can be ~10x faster: a
# descheduled second thread stalls every parallel op.
torch_threads: null
