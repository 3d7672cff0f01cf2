"""Compare factor-graph training variants on validation robots that no library or test holds.

    python scripts/validate_models.py                    # every variant, ~2 minutes
    python scripts/validate_models.py paper expanded     # some of them

Validation cells: four robots drawn with dcgait.robot.sample_morphology from seed 2028 (the
expanded library draws from 9, the "beyond" test robots from 2027) plus the normal and tall
presets, at 0.015 and 0.035 m (heights no library holds). Each variant is trained, its 8 beams
per cell rolled out twice (seeds from 3,000,000, which neither the GA nor any experiment
uses), and the best beam's median kept; the script prints the mean and median over cells.
The shipped expanded model is the plain ``expanded`` variant: no other was clearly better
(README, "Beyond the paper").
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import torch
import yaml
from omegaconf import OmegaConf

from dcgait.evaluators import make_evaluator
from dcgait.factor_graph import FactorGraph, train
from dcgait.features import Discretization, FeatureSpec, LabelledSet
from dcgait.library import DEFAULT_LIBRARY, EXPANDED_LIBRARY, BehaviorLibrary
from dcgait.robot import PRESETS, sample_morphology
from dcgait.search import infer_beams, median_reward, verify
from dcgait.sim import SimConfig, Terrain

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("variants", nargs="*", help="default: all")
    args = parser.parse_args()
    torch.set_num_threads(1)
    paper, expanded = BehaviorLibrary.load(DEFAULT_LIBRARY), BehaviorLibrary.load(
        EXPANDED_LIBRARY)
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
    }
    unknown = set(args.variants) - set(variants)
    if unknown:
        parser.error(f"unknown variant(s) {sorted(unknown)}; choose from {list(variants)}")
    robots = validation_robots()
    with make_evaluator("pool", SimConfig()) as ev:
        for name in args.variants or variants:
            start = time.perf_counter()
            features, examples, weights, overrides = variants[name]
            features = FeatureSpec(spec[features])
            discretization = Discretization(features.levels)
            data = LabelledSet.from_library(examples, features, discretization, weights)
            model, _ = train(FactorGraph(features), data, {**defaults, **overrides}, seed=0)
            scores = []
            for robot in robots:
                for height in HEIGHTS:
                    beams = infer_beams(model, features, discretization, robot, height)[1]
                    results, best = verify(beams, robot, Terrain(obstacle_height=height), ev,
                                           SEEDS)
                    scores.append(median_reward(results[best]))
            print(f"{name:26s} mean {statistics.mean(scores):6.3f} median "
                  f"{statistics.median(scores):6.3f}  cells "
                  f"{' '.join(f'{s:5.2f}' for s in scores)}  "
                  f"({time.perf_counter() - start:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
