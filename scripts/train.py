"""Train the factor graph on a behavior library.

    python scripts/train.py                                  # shipped library, paper features
    python scripts/train.py library.path=runs/library.json seed=3
    python scripts/train.py features=small train.lr=0.05 train.epochs=200
    python scripts/train.py --config-name train_expanded   # paper + expanded library, damage
    python scripts/train.py held_out=true                  # also leave-one-out accuracies

Writes ``model.pt`` (checkpoint with provenance) and TensorBoard events (``tensorboard/``) into
the Hydra run directory (``outputs/<date>/<time>/``).
"""

from __future__ import annotations

from pathlib import Path

import hydra
import torch
from _cli import exit_on_user_error
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from dcgait._io import atomic_write_text
from dcgait.factor_graph import FactorGraph, TrainConfig, leave_one_out, save_checkpoint, train
from dcgait.features import Discretization, FeatureSpec, LabelledSet
from dcgait.library import load_libraries
from dcgait.provenance import file_sha256, provenance


@hydra.main(config_path="../conf", config_name="train", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    config = OmegaConf.to_container(cfg, resolve=True)
    if cfg.torch_threads:
        torch.set_num_threads(cfg.torch_threads)
    train_cfg = TrainConfig.from_mapping(config["train"])
    spec = FeatureSpec.from_dict(config["features"])
    discretization = Discretization(spec.levels)
    paths = [Path(cfg.library.path)] + [Path(p) for p in cfg.get("extra_libraries") or []]
    library = load_libraries(paths)
    data = LabelledSet.from_library(library, spec, discretization)
    out = Path(HydraConfig.get().runtime.output_dir)
    print(f"{len(library)} examples -> {len(data):,} labelled correspondences, {spec}")
    model, metrics = train(FactorGraph(spec), data, train_cfg, log_dir=out / "tensorboard",
                           seed=cfg.seed)
    record = provenance(config, cfg.seed, library=str(paths[0].resolve()),
                        library_provenance=library.provenance, metrics=metrics,
                        extra_libraries=[str(p.resolve()) for p in paths[1:]],
                        library_sha256={str(p.resolve()): file_sha256(p) for p in paths})
    path = save_checkpoint(out / "model.pt", model, discretization, record)
    state = "converged" if metrics["converged"] else "not converged"
    print(f"epochs {metrics['epochs']} ({state}, {metrics['seconds']:.1f} s): "
          f"loss {metrics['loss']:.5f}, nearest-level accuracy "
          f"{metrics['nearest_level_accuracy']:.4f}")
    print(f"wrote {path}")
    if cfg.held_out:
        lines = ["| held out | model | context-free (most common level) |", "|---|---|---|"]
        for by in ("example", "context"):
            result = leave_one_out(library, spec, discretization, train_cfg, seed=cfg.seed, by=by)
            lines.append(f"| one {by} at a time | {result['accuracy']:.3f} | "
                         f"{result['context_free']:.3f} |")
        table = "\n".join(lines) + "\n"
        atomic_write_text(out / "held_out.md", "Nearest-level accuracy on held-out gaits "
                          f"(chance {1 / spec.levels:.3f}):\n\n" + table)
        print(table, end="")


if __name__ == "__main__":
    main()
