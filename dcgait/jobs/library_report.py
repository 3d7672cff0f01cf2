"""Check the behavior library against random gaits; write ``library_report.md``.

    dcgait report [evaluator=serial] [library=path/to/library.json]

For every entry, on seeds no GA run or re-selection saw: the GA gait's median reward over
``rollouts`` seeded rollouts against its GA training fitness (how optimistic the label is),
against the median (and best) of ``random_candidates`` uniformly random gaits, one rollout
each, on the same terrain, and against its own axes with the coupling replaced — by K = 0
and by ``coupling_draws`` random symmetric zero-diagonal K (the median of their medians) —
which says whether the coordination the GA found is worth anything. Then, when the library
has the ``normal`` robot at 0 and 0.05 m, the paper's Fig. 5 red-versus-blue claim (the GA
gait for 0.05 m obstacles against the flat-ground gait, both on 0.05 m obstacles), and the
hand-designed tripod gait from random phases on flat ground.
"""

from __future__ import annotations

import logging
import statistics
from pathlib import Path

import hydra
import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from scipy.stats import wilcoxon
from tqdm import tqdm

from dcgait._io import atomic_write_text
from dcgait.cpg import tripod_params
from dcgait.ga import RolloutFitness, random_params
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config, terrain
from dcgait.library import BehaviorLibrary
from dcgait.provenance import git_revision
from dcgait.studies.stats import effect

log = logging.getLogger("dcgait.report")


def entry_rollouts(cfg: DictConfig, ev, ex, k: int, seeds: list[int],
                   ) -> tuple[float, float, float, list[float]]:
    """Entry ``k``'s GA gait on ``seeds``: its median, with K = 0, with random symmetric K (the
    median of ``coupling_draws`` draws' medians), and one rollout of each random gait."""
    world = terrain(cfg, **ex.terrain)
    gait = ex.params_tensor()
    recoupled = gait.repeat(1 + cfg.coupling_draws, 1).reshape(-1, 6, 8)
    recoupled[0, :, 2:] = 0.0
    draws = random_params(cfg.coupling_draws, torch.Generator().manual_seed(cfg.seed + 500 + k))
    recoupled[1:, :, 2:] = draws.reshape(-1, 6, 8)[:, :, 2:]
    medians = RolloutFitness(ev, ex.morphology, world, seeds)(
        torch.cat([gait[None], recoupled.reshape(-1, 48)]))
    rand = random_params(cfg.random_candidates, torch.Generator().manual_seed(cfg.seed + k))
    rand_seeds = [cfg.seed + i for i in range(cfg.random_candidates)]
    results = ev.evaluate(ex.morphology, world, rand, rand_seeds)
    return (float(medians[0]), float(medians[1]), float(medians[2:].median()),
            [r.reward for r in results])


def claims(cfg: DictConfig, ev, library: BehaviorLibrary, seeds: list[int]) -> list[str]:
    """Fig. 5's claim (the normal robot's 0.05 m gait against its flat-ground one on 0.05 m
    obstacles) and how far the tripod walks, where the library has those gaits."""
    claim = []
    if library.select("normal", 0.0) and library.select("normal", 0.05):
        normal = {h: max(library.select("normal", h), key=lambda e: e.reward)
                  for h in (0.0, 0.05)}
        world = terrain(cfg, obstacle_height=0.05)
        per_seed = RolloutFitness(ev, normal[0.05].morphology, world, seeds).rewards(
            torch.stack([normal[0.05].params_tensor(), normal[0.0].params_tensor()]))
        on_obstacles = np.median(per_seed.numpy(), axis=1)  # as RolloutFitness's medians
        p = wilcoxon(per_seed[0].numpy(), per_seed[1].numpy()).pvalue
        claim = [f"Fig. 5 claim (normal robot, 0.05 m obstacles, median of "
                 f"{cfg.rollouts}): gait learned for 0.05 m {on_obstacles[0]:.3f} vs gait "
                 f"learned on flat ground {on_obstacles[1]:.3f} ({normal[0.05].id} vs "
                 f"{normal[0.0].id}; Wilcoxon paired by seed p = {p:.3g}).\n"]
    normal_robot = library.select("normal")[0].morphology if library.select("normal") \
        else None
    if normal_robot is not None:
        walks = ev.evaluate(normal_robot, terrain(cfg, obstacle_height=0.0),
                            tripod_params().repeat(len(seeds), 1), seeds)
        claim.append(f"The tripod gait (`dcgait.cpg.tripod_params`) from random phases on "
                     f"flat ground walks a median "
                     f"{statistics.median(r.y_dist for r in walks):.3f} m along +Y in the "
                     f"scored window (reward "
                     f"{statistics.median(r.reward for r in walks):.3f}).\n")
    return claim


@hydra.main(config_path="../conf", config_name="library_report", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    library = BehaviorLibrary.load(cfg.library.path)
    seeds = [cfg.seed + i for i in range(cfg.rollouts)]
    rows, wins, gaps, label_gaps, coupling_matters = [], 0, [], [], [0, 0]
    selection_gaps = []
    pairs = {"K = 0": [], "random K": [], "random median": []}  # (GA, rival) per entry
    with evaluator(cfg, sim_config(cfg)) as ev:
        for k, ex in enumerate(tqdm(library, desc="library entries")):
            ga, k_zero, k_random, rewards = entry_rollouts(cfg, ev, ex, k, seeds)
            coupling_matters[0] += ga - k_zero >= 0.1
            coupling_matters[1] += ga - k_random >= 0.1
            pairs["K = 0"].append((ga, k_zero))
            pairs["random K"].append((ga, k_random))
            trained = float(ex.ga.get("training_fitness", ex.reward))
            gaps.append(trained - ga)
            label_gaps.append(ex.reward - ga)
            selection_gaps.append(ex.ga.get("honest", {}).get("selection_reward", ex.reward) - ga)
            random_median = statistics.median(rewards)
            pairs["random median"].append((ga, random_median))
            wins += ga > random_median
            rows.append(f"| {ex.id} | {trained:.3f} | {ex.reward:.3f} | {ga:.3f} | {k_zero:.3f} "
                        f"| {k_random:.3f} "
                        f"| {random_median:.3f} | {max(rewards):.3f} | "
                        f"{'yes' if ga > random_median else 'NO'} |")
        claim = claims(cfg, ev, library, seeds)
    label = effect(label_gaps)
    lines = ["# Behavior library report\n",
             f"library `{cfg.library.path}` ({len(library)} entries, git "
             f"{library.provenance.get('git_revision', '?')}); report code git "
             f"{git_revision()}\n",
             f"GA gait: median of {cfg.rollouts} seeded rollouts (seeds {seeds[0]}..{seeds[-1]}); "
             f"random: {cfg.random_candidates} uniform gaits (symmetric K, zero diagonal), one "
             f"rollout each.\n",
             "| entry | GA fitness (training) | reward (stored) | GA median | "
             "same a, b, K = 0 | same a, b, random K | random median | random best | "
             "GA > random median |",
             "|---|---|---|---|---|---|---|---|---|", *rows,
             f"\nGA beats the random median on {wins} of {len(library)} entries.\n",
             f"Mean GA training fitness minus fresh median: {statistics.mean(gaps):+.3f} "
             f"(max {max(gaps):+.3f}); the re-selection median (which chose the gait) minus "
             f"fresh median: {statistics.mean(selection_gaps):+.3f}; stored reward minus "
             f"fresh median: {label.mean:+.3f} [{label.low:+.3f}, {label.high:+.3f}] (mean "
             f"over entries, 95 % bootstrap CI).\n",
             f"Replacing the coupling lowers the fresh median by at least 0.1 in "
             f"{coupling_matters[0]} of {len(library)} entries with K = 0 and in "
             f"{coupling_matters[1]} of {len(library)} with random symmetric K (the median of "
             f"{cfg.coupling_draws} draws).\n",
             "Across entries (Wilcoxon signed-rank, GA fresh median paired with the rival's by "
             "entry): " + "; ".join(f"GA vs {name} p = {wilcoxon(*zip(*v)).pvalue:.3g}"
                                    for name, v in pairs.items()) + ".\n", *claim]
    out = Path(HydraConfig.get().runtime.output_dir) / "library_report.md"
    atomic_write_text(out, "\n".join(lines))
    log.info("\n".join(lines))
    log.info(f"wrote {out}")


if __name__ == "__main__":
    main()
