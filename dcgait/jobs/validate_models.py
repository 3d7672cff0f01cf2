"""Compare factor-graph training variants on validation robots that no library or test holds.

    dcgait validate                              # every variant, ~7 minutes
    dcgait validate "variants=[paper,expanded]"  # some of them

Variants (``variants=[...]``): paper, expanded, expanded_budget_weighted, expanded_l2x10,
expanded_only, expanded_adapted, expanded_adapted_l2x10.

Intact validation cells: four robots drawn with dcgait.robot.sample_morphology from seed 2028
(the expanded library draws from 9, the "beyond" test robots from 2027) plus the normal and
tall presets, at 0.015 and 0.035 m (heights no library holds). Each variant is trained, its 8
beams per cell rolled out twice (seeds from 3,000,000, which neither the GA nor any
experiment uses), and the best beam's median kept; the script prints the mean and median.

Damaged validation cells: the normal and tall presets with faults drawn as the adaptation
library draws them but from seed 2028 (it draws from 11, the "beyond" test faults are fixed
by hand), two per preset at 0.01 and 0.04 m. Per cell, the variant's best damage-aware beam
on the damaged robot against the gait it ran before the damage (its best beam for the
intact robot, chosen on the intact robot) on the damaged robot — the "beyond" protocol on
2 rollouts; the script prints the wins and the mean gain. The shipped expanded model is the
``expanded_adapted_l2x10`` variant (`docs/results.md`, "Unseen robots and failed joints").

    dcgait validate protocols=true     # ~4 minutes

compares, for the shipped variant on the damaged validation cells, ways of spending the
paper's 64 rollouts: its 8 beams x 8 rollouts; 16 proposals (beams, then draws from the
model's distributions) x 2 rollouts and the 4 best x 8 more (dcgait.verify.screen, the
``adapt`` setting of conf/beyond/default.yaml); 32 x 1 and 4 x 8; and the 16 x 2 screening of
the intact robot's distribution and of uniform draws. Each kept gait and the intact gait are
judged on 8 fresh rollouts (seeds from 3,000,300).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import hydra
import torch
import yaml
from omegaconf import DictConfig, OmegaConf

from dcgait.factor_graph import FactorGraph
from dcgait.features import Discretization, FeatureSpec
from dcgait.ga import random_params
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config
from dcgait.library import (
    ADAPTED_LIBRARY,
    DEFAULT_LIBRARY,
    EXPANDED_LIBRARY,
    BehaviorLibrary,
)
from dcgait.plans import adapted_plan
from dcgait.robot import PRESETS, sample_morphology
from dcgait.sim import Terrain
from dcgait.studies.paper import gm_proposals
from dcgait.training import LabelledSet, train
from dcgait.verify import median_reward, screen, verify

REPO = Path(__file__).resolve().parent.parent
HEIGHTS = (0.015, 0.035)
SEEDS = [3_000_000, 3_000_001]


def validation_robots() -> list:
    ranges = yaml.safe_load((REPO / "conf/library/expanded.yaml").read_text())
    ranges = ranges["library"]["sampled"]["ranges"]
    g = torch.Generator().manual_seed(2028)
    return [sample_morphology(f"val{i}", g, ranges, symmetry) for i, symmetry in
            enumerate(("symmetric", "pairs", "sides", "free"))] + [PRESETS["normal"],
                                                                    PRESETS["tall"]]


def validation_damaged(paper: BehaviorLibrary) -> list:
    """(damaged robot, height) of the damaged validation cells."""
    config = yaml.safe_load((REPO / "conf/library/adapted.yaml").read_text())
    config = {**config["library"]["adapted"], "seed": 2028, "heights": [0.01, 0.04],
              "faults_per_cell": 2}
    return [(robot, height) for robot, height, _, _ in adapted_plan(config, paper)]


def best_beam(model, robot, height, ev) -> tuple:
    """(best beam's median reward, its parameters) of the model's 8 beams on ``robot``."""
    beams = model.beams(robot, height)[1]
    results, best = verify(beams, robot, Terrain(obstacle_height=height), ev, SEEDS)
    return median_reward(results[best]), beams[best:best + 1]


def compare_protocols(model, examples, damaged, ev) -> None:
    """Print, per way of spending 64 rollouts, its wins and mean gain over the intact gait."""
    chose = [3_000_100 + i for i in range(8)]
    first = [3_000_200 + i for i in range(2)]
    fresh = [3_000_300 + i for i in range(8)]
    params = torch.stack([ex.params_tensor() for ex in examples])
    low, high = params.min(0).values, params.max(0).values
    gains: dict[str, list[float]] = {}
    for index, (robot, height) in enumerate(damaged):
        world, g = Terrain(obstacle_height=height), torch.Generator().manual_seed(index)
        intact = model.beams(robot.intact, height)[1]
        kept = {"intact": intact[verify(intact, robot.intact, world, ev, chose)[1]][None]}
        beams = model.beams(robot, height)[1]
        kept["beams 8 x 8"] = beams[verify(beams, robot, world, ev, chose)[1]][None]
        for name, proposals, rounds in (
                ("screened 16 x 2, 4 x 8", gm_proposals(model, robot, height, 16, 8, g), first),
                ("screened 32 x 1, 4 x 8", gm_proposals(model, robot, height, 32, 8, g),
                 first[:1]),
                ("damage hidden, 16 x 2, 4 x 8", gm_proposals(
                    model, robot.intact, height, 16, 8, g), first),
                ("random, 16 x 2, 4 x 8", random_params(
                    16, g, symmetric=True, low=low, high=high), first)):
            kept[name] = proposals[screen(proposals, robot, world, ev, rounds, chose, 4)[1]][None]
        results, _ = verify(torch.cat(list(kept.values())), robot, world, ev, fresh)
        rewards = dict(zip(kept, (median_reward(rs) for rs in results)))
        for name in list(kept)[1:]:
            gains.setdefault(name, []).append(rewards[name] - rewards["intact"])
        print(f"{robot.name} {height:.2f} m: " + " ".join(
            f"{name.split(',')[0]} {r:+.3f}" for name, r in rewards.items()), flush=True)
    for name, g in gains.items():
        print(f"{name:30s} beats the intact gait {sum(x > 0 for x in g)} of {len(g)}, mean "
              f"gain {statistics.mean(g):+.3f}", flush=True)


@hydra.main(config_path="../conf", config_name="validate_models", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    torch.set_num_threads(1)
    paper, expanded, adapted = (BehaviorLibrary.load(p) for p in (
        DEFAULT_LIBRARY, EXPANDED_LIBRARY, ADAPTED_LIBRARY))
    spec = {name: yaml.safe_load((REPO / f"conf/features/{name}.yaml").read_text())
            for name in ("paper", "expanded")}
    defaults = OmegaConf.to_container(OmegaConf.load(REPO / "conf/train/default.yaml"))
    both = list(paper) + list(expanded)
    variants = {  # name: (features, examples, example weights, training overrides)
        "paper": ("paper", list(paper), None, {}),
        "expanded": ("expanded", both, None, {}),
        # the paper's gaits had 4x the GA budget (1,100 vs 280 rollouts): count them 4x
        "expanded_budget_weighted": ("expanded", both,
                                     [4.0] * len(paper) + [1.0] * len(expanded), {}),
        "expanded_l2x10": ("expanded", both, None, {"l2": 1e-3}),
        "expanded_only": ("expanded", list(expanded), None, {}),
        "expanded_adapted": ("expanded", both + list(adapted), None, {}),
        "expanded_adapted_l2x10": ("expanded", both + list(adapted), None, {"l2": 1e-3}),
    }
    unknown = set(cfg.variants) - set(variants)
    if unknown:
        raise ValueError(f"variants: unknown {sorted(unknown)}; choose from {list(variants)}")
    robots, damaged = validation_robots(), validation_damaged(paper)
    with evaluator(cfg, sim_config(cfg)) as ev:
        def trained(name):
            """(model, examples) of a variant, trained with seed 0."""
            features, examples, weights, overrides = variants[name]
            features = FeatureSpec(spec[features])
            data = LabelledSet.from_library(examples, features,
                                            Discretization(features.levels), weights)
            model, _ = train(FactorGraph(features), data, {**defaults, **overrides}, seed=0)
            return model, examples

        if cfg.protocols:
            compare_protocols(*trained("expanded_adapted_l2x10"), damaged, ev)
            return
        for name in cfg.variants or variants:
            start = time.perf_counter()
            model, _ = trained(name)
            scores = [best_beam(model, robot, height, ev)[0]
                      for robot in robots for height in HEIGHTS]
            gains, intact = [], {}  # each preset and height has two faults: one intact gait
            for robot, height in damaged:
                adapted_reward, _ = best_beam(model, robot, height, ev)
                key = (robot.coxa, robot.femur, robot.tibia, height)
                if key not in intact:
                    intact[key] = best_beam(model, robot.intact, height, ev)[1]
                before = intact[key]
                results, _ = verify(before, robot, Terrain(obstacle_height=height), ev, SEEDS)
                gains.append(adapted_reward - median_reward(results[0]))
            print(f"{name:26s} intact: mean {statistics.mean(scores):6.3f} median "
                  f"{statistics.median(scores):6.3f}  cells "
                  f"{' '.join(f'{s:5.2f}' for s in scores)}", flush=True)
            print(f"{'':26s} damaged: beats the intact gait {sum(g > 0 for g in gains)} of "
                  f"{len(gains)}, mean gain {statistics.mean(gains):+.3f}  gains "
                  f"{' '.join(f'{g:+5.2f}' for g in gains)}  "
                  f"({time.perf_counter() - start:.0f} s)", flush=True)

if __name__ == "__main__":
    main()
