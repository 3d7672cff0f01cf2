"""Train the factor graph on a behavior library.

    dcgait train                                  # shipped library, paper features
    dcgait train library.path=runs/library.json seed=3
    dcgait train features=small train.lr=0.05 train.epochs=200
    dcgait train --config-name train_expanded   # paper + expanded library, damage
    dcgait train held_out=true                  # also leave-one-out accuracies
    dcgait train model=modes                    # the gait-mode model (dcgait.gait_modes)

Writes ``model.pt`` (checkpoint with provenance; ``modes.pt`` with ``model=modes``) and
TensorBoard events (``tensorboard/``) into the Hydra run directory (``outputs/<date>/<time>/``).
"""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from scipy.stats import wilcoxon
from tqdm import tqdm

from dcgait._io import atomic_write_text
from dcgait.baselines import context_key, leave_one_out, split_contexts
from dcgait.features import Discretization, FeatureSpec
from dcgait.gait_modes import train_from_config as modes_from_config
from dcgait.jobs._cli import exit_on_user_error
from dcgait.library import load_libraries
from dcgait.training import TrainConfig, library_paths, train_from_config

log = logging.getLogger("dcgait.train")


@hydra.main(config_path="../conf", config_name="train", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    config = OmegaConf.to_container(cfg, resolve=True)
    if cfg.torch_threads:
        torch.set_num_threads(cfg.torch_threads)
    out = Path(HydraConfig.get().runtime.output_dir)
    modes = config.get("model", {}).get("kind", "paper") == "modes"
    path, metrics = (modes_from_config if modes else train_from_config)(config, out)
    if "modes" in metrics:
        log.info(f"{metrics['modes']} gait modes ({metrics['seconds']:.1f} s): loss "
                 f"{metrics['loss']:.5f}, best gait of its context first in "
                 f"{metrics['top1']:.0%} of the contexts")
    else:
        state = "converged" if metrics["converged"] else "not converged"
        log.info(f"epochs {metrics['epochs']} ({state}, {metrics['seconds']:.1f} s): "
                 f"loss {metrics['loss']:.5f}, nearest-level accuracy "
                 f"{metrics['nearest_level_accuracy']:.4f}")
    log.info(f"wrote {path}")
    if cfg.held_out:
        spec = FeatureSpec.from_dict(config["features"])
        report = held_out_report(load_libraries(library_paths(config)), spec,
                                 Discretization(spec.levels),
                                 TrainConfig.from_mapping(config["train"]), cfg)
        atomic_write_text(out / "held_out.md", report)
        log.info(report.rstrip())


def held_out_report(library, spec: FeatureSpec, discretization: Discretization,
                    train_cfg: TrainConfig, cfg: DictConfig) -> str:
    """Held-out nearest-level accuracy beside the most-common-level predictor: one example
    at a time and one context at a time with the configured penalties; then the penalties
    (``held_out_l2`` x ``held_out_context_l2``) chosen on the validation contexts
    (:func:`dcgait.baselines.split_contexts`) and judged once on the test contexts."""
    def run(by, config=train_cfg, contexts=None):
        return leave_one_out(library, spec, discretization, config, seed=cfg.seed, by=by,
                             contexts=contexts)

    def penalties(config: TrainConfig) -> str:
        return f"{config.l2:g} | {config.context_l2 if config.context_l2 else config.l2:g}"

    lines = [f"Nearest-level accuracy on held-out gaits (chance {1 / spec.levels:.3f}); "
             f"optimizer {train_cfg.optimizer}. L2: the penalty of every weight; context L2: "
             "that of the weights on context features other than the behavior's (above L2, "
             "the model leans toward the library's level frequencies).", "",
             "| held out | L2 | context L2 | model | context-free (most common level) | "
             "retrieval (nearest context's gait) |", "|---|---|---|---|---|---|"]
    for by in ("example", "context"):
        result = run(by)
        lines.append(f"| one {by} at a time | {penalties(train_cfg)} | "
                     f"{result['accuracy']:.3f} | {result['context_free']:.3f} | "
                     f"{result['retrieval']:.3f} |")
    validation, test = split_contexts(library, seed=cfg.split_seed)
    names = {context_key(e): f"{e.morphology.name} {e.obstacle_height:.3f} m" for e in library}
    grid = [replace(train_cfg, l2=float(l2), context_l2=None if c is None else float(c))
            for l2 in sorted(cfg.held_out_l2)
            for c in cfg.held_out_context_l2 if c is None or float(c) > float(l2)]
    scores = [(config, run("context", config, validation))
              for config in tqdm(grid, desc="penalties on validation contexts")]
    best = max(scores, key=lambda s: s[1]["accuracy"])[0]
    for config, result in scores:
        lines.append(f"| {len(validation)} validation contexts, one at a time | "
                     f"{penalties(config)}{' (chosen)' if config is best else ''} | "
                     f"{result['accuracy']:.3f} | {result['context_free']:.3f} | "
                     f"{result['retrieval']:.3f} |")
    final = run("context", best, test)
    lines.append(f"| **{len(test)} test contexts, one at a time** | {penalties(best)} | "
                 f"**{final['accuracy']:.3f}** | **{final['context_free']:.3f}** | "
                 f"**{final['retrieval']:.3f}** |")
    pairs = list(final["per_example"].values())  # (model, context-free, retrieval) each

    def verdict(rival: str, name: str) -> str:
        """Above the rival or not, with the paired Wilcoxon test over the held-out examples."""
        column = {"context_free": 1, "retrieval": 2}[rival]
        mine = [p[0] for p in pairs]
        theirs = [p[column] for p in pairs]
        side = "above" if final["accuracy"] > final[rival] else "not above"
        if all(a == b for a, b in zip(mine, theirs)):
            return f"{side} {name} (equal on every example)"
        p_value = float(wilcoxon(mine, theirs).pvalue)
        return (f"{side} {name} ({final['accuracy']:.3f} vs {final[rival]:.3f}; paired "
                f"Wilcoxon over the {len(pairs)} held-out examples p = {p_value:.2g}, "
                f"{'significant' if p_value < 0.05 else 'not significant'} at 0.05)")

    lines += ["", f"On the test contexts, with the penalties the validation contexts chose, "
              f"the model is {verdict('context_free', 'the context-free predictor')} and "
              f"{verdict('retrieval', 'retrieval')}. Split seed "
              f"{cfg.split_seed}; validation: "
              + ", ".join(names[k] for k in validation) + "; test: "
              + ", ".join(names[k] for k in test) + "."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
