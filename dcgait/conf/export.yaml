# dcgait export: the robot's artifacts from a trained model — robot_inference.pt
# (TorchScript: context -> 8 beams), cpg.pt (TorchScript CPG: beam -> joint targets) and, for
# the paper's factor graph, scoring_program.pt2 (torch.export: context -> log p(phi = true)).
# They need torch, not dcgait.
defaults:
  - features: paper   # the features the checkpoint must have been trained with
  - model: modes      # which shipped model, when checkpoint is null
  - override hydra/job_logging: dcgait
  - _self_
# The trained model (dcgait train writes model.pt into its run directory).
# null: the shipped model of the `model` group (dcgait/data/modes.pt; model=paper:
# dcgait/data/model.pt, the paper's factor graph, also written as a torch.export program)
checkpoint: null
# Where the artifacts go; by default the Hydra run directory (outputs/<date>/<time>/).
out_dir: ${hydra:runtime.output_dir}
beam_width: 8
