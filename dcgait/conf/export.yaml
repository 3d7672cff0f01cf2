# dcgait export: the robot's artifacts from a trained checkpoint — robot_inference.pt
# (TorchScript: context -> 8 beams), cpg.pt (TorchScript CPG: beam -> joint targets) and
# scoring_program.pt2 (torch.export: context -> log p(phi = true)). They need torch, not dcgait.
defaults:
  - features: paper   # the features the checkpoint must have been trained with
  - override hydra/job_logging: dcgait
  - _self_
# The trained model (dcgait train writes model.pt into its run directory).
checkpoint: ${data:model.pt}
# Where the artifacts go; by default the Hydra run directory (outputs/<date>/<time>/).
out_dir: ${hydra:runtime.output_dir}
beam_width: 8
