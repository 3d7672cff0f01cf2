# dcgait build-library: one GA run per library entry; resumable.
defaults:
  - sim: default
  - cpg: default
  - terrain: flat
  - evaluator: pool
  - ga: default
  - library: paper
  - override hydra/job_logging: dcgait
  - _self_
library:
  # Where a build writes: a file in the folder it is run from, never the shipped data unless
  # library.path names it (library.path=dcgait/data/library.json rebuilds the shipped one).
  path: ${hydra:runtime.cwd}/${library.file}
