"""Export a trained model for the robot (TorchScript, and torch.export for a factor graph).

    dcgait export                                   # the shipped dcgait/data/modes.pt
    dcgait export model=paper                       # the paper's dcgait/data/model.pt
    dcgait export checkpoint=outputs/.../model.pt out_dir=robot/
    dcgait export features=small checkpoint=...    # a model of other features

Writes ``robot_inference.pt`` and ``cpg.pt`` into ``out_dir`` (by default the Hydra run
directory), and for a factor graph ``scoring_program.pt2``; see their ``context.md`` and
``joint_targets.md`` extra files.
"""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from dcgait.export import export_program, export_torchscript
from dcgait.features import FeatureSpec
from dcgait.gait_modes import is_modes_file
from dcgait.jobs._cli import exit_on_user_error
from dcgait.provenance import provenance
from dcgait.registry import DEFAULT_MODEL, DEFAULT_MODES

log = logging.getLogger("dcgait.export")


@hydra.main(config_path="../conf", config_name="export", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    config = OmegaConf.to_container(cfg, resolve=True)
    spec = FeatureSpec.from_dict(config["features"])
    out_dir = Path(cfg.out_dir)
    record = provenance(config)
    checkpoint = cfg.checkpoint or (DEFAULT_MODES if cfg.model.kind == "modes"
                                    else DEFAULT_MODEL)
    inference, cpg = export_torchscript(checkpoint, out_dir / "robot_inference.pt", spec,
                                        cfg.beam_width, record)
    written = [inference, cpg]
    if not is_modes_file(checkpoint):  # the scoring program is the factor graph's table
        written.append(export_program(checkpoint, out_dir / "scoring_program.pt2", spec,
                                      record))
    for path in written:
        log.info(f"wrote {path}")


if __name__ == "__main__":
    main()
