"""Check the behavior library against random gaits; write ``library_report.md``.

    python scripts/library_report.py [evaluator=serial] [library=path/to/library.json]

For every entry: the GA gait's median reward over ``rollouts`` seeded rollouts against the
median (and best) of ``random_candidates`` uniformly random gaits, one rollout each, on the
same terrain. Then, when the library has the ``normal`` robot at 0 and 0.05 m, the paper's
Fig. 5 red-versus-blue claim: the GA gait for 0.05 m obstacles against the flat-ground gait,
both on 0.05 m obstacles.
"""

from __future__ import annotations

import statistics
from pathlib import Path

import hydra
import torch
from _cli import evaluator, exit_on_user_error, sim_config, terrain
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from tqdm import tqdm

from dcgait.ga import RolloutFitness, random_params
from dcgait.library import BehaviorLibrary, atomic_write_text
from dcgait.provenance import git_revision


@hydra.main(config_path="../conf", config_name="library_report", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    library = BehaviorLibrary.load(cfg.library_file)
    seeds = [cfg.seed + i for i in range(cfg.rollouts)]
    rows, wins = [], 0
    with evaluator(cfg, sim_config(cfg)) as ev:
        for k, ex in enumerate(tqdm(library, desc="library entries")):
            world = terrain(cfg, **ex.terrain)
            ga = float(RolloutFitness(ev, ex.morphology, world, seeds)(ex.params_tensor()[None]))
            rand = random_params(cfg.random_candidates, torch.Generator().manual_seed(cfg.seed + k))
            rand_seeds = [cfg.seed + i for i in range(cfg.random_candidates)]
            results = ev.evaluate(ex.morphology, world, rand, rand_seeds)
            rewards = [r.reward for r in results]
            random_median = statistics.median(rewards)
            wins += ga > random_median
            rows.append(f"| {ex.id} | {ex.reward:.3f} | {ga:.3f} | {random_median:.3f} | "
                        f"{max(rewards):.3f} | {'yes' if ga > random_median else 'NO'} |")
        claim = []
        if library.select("normal", 0.0) and library.select("normal", 0.05):
            normal = {h: max(library.select("normal", h), key=lambda e: e.reward)
                      for h in (0.0, 0.05)}
            world = terrain(cfg, obstacle_height=0.05)
            on_obstacles = RolloutFitness(ev, normal[0.05].morphology, world, seeds)(
                torch.stack([normal[0.05].params_tensor(), normal[0.0].params_tensor()]))
            claim = [f"Fig. 5 claim (normal robot, 0.05 m obstacles, median of "
                     f"{cfg.rollouts}): gait learned for 0.05 m {on_obstacles[0]:.3f} vs gait "
                     f"learned on flat ground {on_obstacles[1]:.3f} ({normal[0.05].id} vs "
                     f"{normal[0.0].id}).\n"]
    lines = ["# Behavior library report\n",
             f"library `{cfg.library_file}` ({len(library)} entries, git "
             f"{library.provenance.get('git_revision', '?')}); report code git "
             f"{git_revision()}\n",
             f"GA gait: median of {cfg.rollouts} seeded rollouts (seeds {seeds[0]}..{seeds[-1]}); "
             f"random: {cfg.random_candidates} uniform gaits (symmetric K, zero diagonal), one "
             f"rollout each.\n",
             "| entry | GA fitness (training) | GA median | random median | random best "
             "| GA > random median |",
             "|---|---|---|---|---|---|", *rows,
             f"\nGA beats the random median on {wins} of {len(library)} entries.\n", *claim]
    out = Path(HydraConfig.get().runtime.output_dir) / "library_report.md"
    atomic_write_text(out, "\n".join(lines))
    print("\n".join(lines))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
