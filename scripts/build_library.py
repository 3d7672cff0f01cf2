"""Build the offline behavior library: one steady-state GA run per (robot, height, seed).

    python scripts/build_library.py                       # the paper's 27 examples
    python scripts/build_library.py evaluator=ray         # on a Ray cluster (evaluator.address)
    python scripts/build_library.py ga.generations=20 library.path=/tmp/lib.json

Resumable: finished entries (by id) are skipped, an interrupted entry resumes from its GA
checkpoint in ``library.checkpoint_dir``. The library file is rewritten atomically after
every entry, with the run's provenance inside.
"""

from __future__ import annotations

from pathlib import Path

import hydra
from _cli import evaluator, exit_on_user_error, sim_config, terrain
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from dcgait.ga import GAConfig
from dcgait.library import BehaviorLibrary, example_id, learn_example
from dcgait.provenance import provenance
from dcgait.robot import Morphology


def planned_entries(cfg: DictConfig) -> list[tuple[Morphology, float, int]]:
    """(robot, obstacle height, GA seed) of every entry, in build order."""
    plan = []
    for group in cfg.library.entries:
        robot = Morphology.preset(group.robot)
        plan += [(robot, float(h), int(s)) for h in group.heights for s in group.seeds]
    return plan


@hydra.main(config_path="../conf", config_name="build_library", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    path = Path(cfg.library.path)
    ga = GAConfig(**OmegaConf.to_container(cfg.ga, resolve=True))
    sim = sim_config(cfg)
    plan = planned_entries(cfg)
    library = BehaviorLibrary.load(path) if path.exists() else BehaviorLibrary()
    library.provenance = provenance(OmegaConf.to_container(cfg, resolve=True))
    todo = [e for e in plan if example_id(e[0].name, e[1], e[2]) not in library.ids()]
    print(f"library {path}: {len(plan) - len(todo)} of {len(plan)} entries done")
    checkpoints = Path(cfg.library.checkpoint_dir)
    with evaluator(cfg, sim) as ev:
        for robot, height, seed in tqdm(todo, desc="library entries"):
            key = example_id(robot.name, height, seed)
            example = learn_example(
                robot, terrain(cfg, obstacle_height=height), ga, seed, ev,
                behavior=cfg.library.behavior, checkpoint=checkpoints / f"{key}.pt",
                log_dir=checkpoints / "tensorboard" / key,
                provenance=provenance(OmegaConf.to_container(cfg, resolve=True), seed))
            library.add(example)
            library.save(path)
            tqdm.write(f"{key}: reward {example.reward:.3f}")
    print(f"library {path}: {len(library)} entries")


if __name__ == "__main__":
    main()
