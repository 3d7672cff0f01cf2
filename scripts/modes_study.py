"""Whole gaits as beams: the gait-mode model in sample, one context held out, one robot held
out, against retrieval and the paper's factor graph. Measured on fresh rollouts.

    python scripts/modes_study.py
    python scripts/modes_study.py fresh_rollouts=2 out=/tmp/modes   # a quick look
    python scripts/modes_study.py report_only=true   # the report again from rollouts.csv

Every comparison is first gait against first gait (one query, no rollouts to choose by), on
the same fresh seeds, with :mod:`dcgait.studies.stats`' effect statistic (per cell: the mean
paired difference with its bootstrap CI; across cells: the mean of the cells' effects, its
CI over cells, the MDE of a test across cells).

- **One context held out**: for each library context, :func:`~dcgait.gait_modes.fit_modes`
  on the rest, retrieval's nearest gait from the rest and the paper's factor graph retrained
  on the rest (the ``train`` group, seed 0): their first answers. The contexts are split as
  the paper study splits them (:func:`dcgait.baselines.split_contexts`, ``split_seed``): the
  designs (``designs``) are judged on the validation contexts (mean effect against
  retrieval), the best of them once on the test contexts.
- **In sample**: the chosen design trained on the whole library; per context, its first beam,
  the shipped paper model's first beam and every library gait of the context (as learned and
  snapped to the grid). The bar: at least 90 % of the context's best library gait on these
  rollouts (within 0.05 where that gait scores under 0.5).
- **One robot held out**: both models trained without any of a robot's gaits; the first
  beams and retrieval's first gait in each of the robot's library contexts, and the robot's own
  GA gait as the reference.

Writes into ``out``: ``rollouts.csv`` and ``provenance.json``, then from them alone
``summary.json`` and ``report.md``.
"""

from __future__ import annotations

import csv
import json
import logging
from dataclasses import replace
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from dcgait._io import atomic_write_csv, atomic_write_text
from dcgait.baselines import context_key, retrieve, split_contexts
from dcgait.factor_graph import FactorGraph, load_checkpoint
from dcgait.gait_modes import ModesConfig, fit_modes
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config, terrain
from dcgait.library import BehaviorLibrary
from dcgait.provenance import file_sha256, provenance
from dcgait.seeds import SeedPlan
from dcgait.studies.stats import compare, effects_section, median_of
from dcgait.training import LabelledSet, train

log = logging.getLogger("dcgait.modes_study")

LABELS = {"modes": "gait modes, first beam", "retrieval_first": "retrieval, nearest gait",
          "graphical_model_first": "the paper's factor graph, first beam",
          "ga": "the context's best library gait"}


class Rollouts:
    """Fresh rollouts of gaits in cells, each (robot, height, gait, seed) run once."""

    def __init__(self, cfg: DictConfig, ev) -> None:
        self.cfg, self.ev, self.done = cfg, ev, {}

    def rows(self, study: str, method: str, robot, height: float, params: torch.Tensor,
             seeds: list[int], **extra) -> list[dict]:
        key = (robot.name, height, params.numpy().tobytes())
        todo = [s for s in seeds if key + (s,) not in self.done]
        if todo:
            world = terrain(self.cfg, obstacle_height=height)
            results = self.ev.evaluate(robot, world, params.expand(len(todo), -1), todo)
            self.done.update({key + (r.seed,): r for r in results})
        return [{"study": study, "method": method, "robot": robot.name, "height": height,
                 "phase": "fresh", "chosen": True, "seed": s,
                 "reward": self.done[key + (s,)].reward, "x_dist": self.done[key + (s,)].x_dist,
                 "y_dist": self.done[key + (s,)].y_dist, "fell": self.done[key + (s,)].fell,
                 **extra} for s in seeds]


def leave_one_context_out(library, spec, designs: dict, train_cfg: dict, roll: Rollouts,
                          seeds: list[int], keys: list[tuple], split: str) -> list[dict]:
    """For each context of ``keys`` held out: every design's first beam, retrieval's nearest
    gait and the paper model's first beam from the rest, and the context's best gait."""
    rows = []
    for key in keys:
        held = [ex for ex in library if context_key(ex) == key]
        rest = [ex for ex in library if context_key(ex) != key]
        robot, height = held[0].morphology, held[0].obstacle_height
        proposals = {f"modes:{name}": fit_modes(rest, spec, d).beams(robot, height, width=1)[1][0]
                     for name, d in designs.items()}
        proposals |= {"retrieval_first": retrieve(rest, spec, robot, height, 1)[0],
                      "graphical_model_first": _paper(rest, spec, train_cfg).beams(
                          robot, height, width=1)[1][0],
                      "ga": max(held, key=lambda ex: ex.reward).params_tensor()}
        for method, params in proposals.items():
            rows += roll.rows("context", method, robot, height, params, seeds, split=split)
    return rows


def _paper(examples, spec, train_cfg: dict) -> FactorGraph:
    """The paper's factor graph trained on ``examples`` (seed 0), as the studies retrain it."""
    return train(FactorGraph(spec), LabelledSet.from_library(
        examples, spec, FactorGraph(spec).discretization), train_cfg, seed=0)[0]


def in_sample(library, spec, design, paper: FactorGraph, roll: Rollouts, seeds) -> list[dict]:
    model = fit_modes(library, spec, design)
    rows = []
    for key in sorted({context_key(ex) for ex in library}, key=str):
        held = [ex for ex in library if context_key(ex) == key]
        robot, height = held[0].morphology, held[0].obstacle_height
        rows += roll.rows("in_sample", "modes", robot, height,
                          model.beams(robot, height, width=1)[1][0], seeds)
        rows += roll.rows("in_sample", "graphical_model_first", robot, height,
                          paper.beams(robot, height, width=1)[1][0], seeds)
        for ex in held:
            rows += roll.rows("in_sample", f"library:{ex.id}", robot, height,
                              ex.params_tensor(), seeds)
            rows += roll.rows("in_sample", f"snapped:{ex.id}", robot, height,
                              paper.discretization.snap(ex.params_tensor()), seeds)
    return rows


def leave_one_robot_out(library, spec, design, train_cfg, roll: Rollouts, seeds) -> list[dict]:
    rows = []
    for name in sorted({ex.morphology.name for ex in library}):
        rest = [ex for ex in library if ex.morphology.name != name]
        held = [ex for ex in library if ex.morphology.name == name]
        modes, paper = fit_modes(rest, spec, design), _paper(rest, spec, train_cfg)
        for height in sorted({ex.obstacle_height for ex in held}):
            robot = held[0].morphology
            best = max((ex for ex in held if ex.obstacle_height == height),
                       key=lambda ex: ex.reward)
            for method, params in (
                    ("modes", modes.beams(robot, height, width=1)[1][0]),
                    ("retrieval_first", retrieve(rest, spec, robot, height, 1)[0]),
                    ("graphical_model_first", paper.beams(robot, height, width=1)[1][0]),
                    ("ga", best.params_tensor())):
                rows += roll.rows("robot", method, robot, height, params, seeds)
    return rows


def fit_check(library, spec, design, train_cfg: dict) -> dict:
    """Can each model fit its data? Trained on one example per context (the first) and on
    the whole library: in how many contexts its first beam is one of the context's own gaits'
    levels exactly, and the median and least number of the 48 levels it shares with them."""
    first = list({context_key(ex): ex for ex in reversed(list(library))}.values())[::-1]
    out = {}
    for data_name, examples in (("one_per_context", first), ("library", list(library))):
        for model_name, model in (("modes", fit_modes(examples, spec, design)),
                                  ("paper", _paper(examples, spec, train_cfg))):
            matched = []
            for key in dict.fromkeys(context_key(ex) for ex in examples):
                own = [ex for ex in examples if context_key(ex) == key]
                levels = model.beams(own[0].morphology, own[0].obstacle_height, width=1)[0][0]
                matched.append(max(int((model.discretization.to_levels(ex.params_tensor())
                                        == levels).sum()) for ex in own))
            out[f"{model_name}:{data_name}"] = {
                "contexts": len(matched), "exact": sum(m == len(levels) for m in matched),
                "median_levels": sorted(matched)[len(matched) // 2], "least_levels": min(matched)}
    return out


def in_sample_table(rows: list[dict]) -> tuple[list[str], dict]:
    """Per context: the first beams against the best library gait, and what the grid costs."""
    lines = ["| context | best library gait (reward) | gait modes, first beam | passes | "
             "paper's model, first beam | passes | best gait snapped to the grid |",
             "|---|---|---|---|---|---|---|"]
    passed = {"modes": 0, "graphical_model_first": 0}
    cells = sorted({(r["robot"], r["height"]) for r in rows})
    for robot, height in cells:
        mine = [r for r in rows if (r["robot"], r["height"]) == (robot, height)]
        gaits = {r["method"].split(":", 1)[1] for r in mine if r["method"].startswith("lib")}
        best_id = max(gaits, key=lambda g: median_of(mine, method=f"library:{g}"))
        best = median_of(mine, method=f"library:{best_id}")
        bar = best - 0.05 if best < 0.5 else 0.9 * best
        cols = []
        for method in passed:
            m = median_of(mine, method=method)
            passed[method] += m >= bar
            cols += [f"{m:.3f}", "yes" if m >= bar else "**no**"]
        lines.append(f"| {robot} {height:.2f} m | {best_id} ({best:.3f}) | {' | '.join(cols)} | "
                     f"{median_of(mine, method=f'snapped:{best_id}'):.3f} |")
    return lines, {"contexts": len(cells), **{f"{m}_passes": n for m, n in passed.items()}}


def report(cfg, record, chosen: str, scores: dict, sample: tuple, comparisons: dict) -> str:
    lines_in, counts, in_sample_effect = sample
    margin = cfg.non_inferiority_margin
    run = record["config"]
    out = ["# Whole gaits as beams: the gait-mode model against retrieval and the paper's model",
           "", f"Code git {record['git_revision']}; library {Path(run['library']['path']).name} "
           f"(sha256 {record['library_sha256'][:12]}); {record['date']}. Generated by "
           f"`scripts/modes_study.py`; every number is this run's.", "",
           f"Every gait is a first answer (one query, no rollouts to choose by), judged on "
           f"{run['fresh_rollouts']} fresh rollouts.", "",
           "## Design, chosen on the validation contexts", "",
           "Mean effect of the first beam against retrieval's nearest gait over the held-out "
           "study's validation contexts (one context held out at a time):", "",
           "| design | settings | mean effect |", "|---|---|---|"]
    out += [f"| {n}{' (chosen)' if n == chosen else ''} | "
            f"{json.dumps(record['config']['designs'][n])} | {s:+.3f} |"
            for n, s in scores.items()]
    fit = record["fit"]
    out += ["", "## Can the model fit its data?", "",
            "Trained on one example per context, and on the whole library: the contexts whose "
            "first beam is one of the context's own gaits exactly, and the median (least) "
            "number of its 48 levels shared with the nearest of them.", "",
            "| model | one example per context | the whole library |", "|---|---|---|"]
    out += [f"| {label} | " + " | ".join(
        f"{f['exact']} of {f['contexts']}; {f['median_levels']} ({f['least_levels']})"
        for f in (fit[f"{name}:one_per_context"], fit[f"{name}:library"])) + " |"
        for name, label in (("modes", "gait modes (chosen design)"),
                            ("paper", "the paper's factor graph (`train` group)"))]
    out += ["", "## In sample", "",
            f"The chosen design trained on the whole library and the shipped paper model; "
            f"passes: at least 90 % of the context's best library gait (on these rollouts), "
            f"or within 0.05 of it where it scores under 0.5. Gait modes pass in "
            f"**{counts['modes_passes']} of {counts['contexts']}** contexts, the paper's model "
            f"in {counts['graphical_model_first_passes']}.", "", *lines_in, ""]
    verdicts = [f"- In sample: the first beam reaches the bar in {counts['modes_passes']} of "
                f"{counts['contexts']} contexts, the paper's model's in "
                f"{counts['graphical_model_first_passes']}; against the paper's model's first "
                f"beam across those contexts {in_sample_effect.text()}, it "
                f"{in_sample_effect.verdict()} it."]
    for title, (vs_retrieval, vs_paper) in comparisons.items():
        out += effects_section(title, [vs_retrieval, vs_paper], LABELS)
        ours, theirs = vs_retrieval.across, vs_paper.across
        verdicts.append(
            f"- {title}: against retrieval's nearest gait {ours.text()}, it {ours.verdict()} "
            f"it and is " + ("" if ours.low > -margin else "not ")
            + f"non-inferior at margin {margin}; against the paper's model {theirs.text()}, "
            f"it {theirs.verdict()} it.")
    over_paper = comparisons["One context held out, the validation contexts"][1].across
    default = (f"On the validation contexts the chosen design's first beam "
               f"{over_paper.verdict()} the paper's model's ({over_paper.text()}), so "
               + ("`dcgait infer` proposes the gait modes' beams by default (`model=modes`; "
                  "`model=paper` for the paper's)." if over_paper.mean > 0 else
                  "`dcgait infer` keeps the paper's factor graph by default."))
    out[out.index("## In sample"):out.index("## In sample")] = ["## Verdicts", "", *verdicts,
                                                                 "", default, ""]
    return "\n".join(out) + "\n"


@hydra.main(config_path="../dcgait/conf", config_name="modes_study", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    if cfg.report_only:
        return write_report(cfg, Path(cfg.out))
    torch.set_num_threads(1)  # the models train as dcgait train trains them (torch_threads)
    paper, paper_provenance = load_checkpoint(cfg.checkpoint)
    spec, library = paper.spec, BehaviorLibrary.load(cfg.library.path)
    base = ModesConfig.from_mapping(OmegaConf.to_container(cfg.model, resolve=True))
    designs = {n: replace(base, **OmegaConf.to_container(d, resolve=True))
               for n, d in cfg.designs.items()}
    record = provenance(OmegaConf.to_container(cfg, resolve=True), base.seed,
                        library_sha256=file_sha256(cfg.library.path),
                        model_git_revision=paper_provenance.get("git_revision"))
    seeds = SeedPlan(cfg.seed).fresh(cfg.fresh_rollouts)
    validation_keys, test_keys = split_contexts(library, cfg.split_seed)
    train_cfg = OmegaConf.to_container(cfg.train, resolve=True)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    with evaluator(cfg, sim_config(cfg)) as ev:
        roll = Rollouts(cfg, ev)
        validation = leave_one_context_out(library, spec, designs, train_cfg, roll, seeds,
                                           validation_keys, "validation")
        scores = {n: compare(validation, f"modes:{n}", "retrieval_first",
                             resamples=cfg.bootstrap_resamples).across.mean for n in designs}
        chosen = max(scores, key=scores.get)
        log.info(f"designs on the validation contexts: {scores}; chosen {chosen}")
        test = leave_one_context_out(library, spec, {chosen: designs[chosen]}, train_cfg, roll,
                                     seeds, test_keys, "test")
        sample_rows = in_sample(library, spec, designs[chosen], paper, roll, seeds)
        robot_rows = leave_one_robot_out(library, spec, designs[chosen], train_cfg, roll, seeds)
    record["fit"] = fit_check(library, spec, designs[chosen], train_cfg)
    rows = validation + test + sample_rows + robot_rows
    atomic_write_csv(out / "rollouts.csv", rows)
    atomic_write_text(out / "provenance.json", json.dumps(record, indent=1) + "\n")
    write_report(cfg, out)


def read_rows(path: Path) -> list[dict]:
    """``rollouts.csv`` as written: numbers as numbers."""
    with path.open() as f:
        return [r | {"height": float(r["height"]), "seed": int(r["seed"]),
                     "reward": float(r["reward"]), "chosen": r["chosen"] == "True"}
                for r in csv.DictReader(f)]


def write_report(cfg: DictConfig, out: Path) -> None:
    """``summary.json`` and ``report.md`` from the run's ``rollouts.csv`` and provenance."""
    rows = read_rows(out / "rollouts.csv")
    record = json.loads((out / "provenance.json").read_text())
    validation = [r for r in rows if r["study"] == "context" and r["split"] == "validation"]
    test = [r for r in rows if r["study"] == "context" and r["split"] == "test"]
    designs = list(dict.fromkeys(r["method"][6:] for r in validation
                                 if r["method"].startswith("modes:")))
    scores = {n: compare(validation, f"modes:{n}", "retrieval_first",
                         resamples=cfg.bootstrap_resamples).across.mean for n in designs}
    chosen = max(scores, key=scores.get)
    context = [r | {"method": "modes"} if r["method"] == f"modes:{chosen}" else r
               for r in validation + test]
    robot_rows = [r for r in rows if r["study"] == "robot"]
    cells = {split: sorted({(r["robot"], r["height"]) for r in part})
             for split, part in (("validation", validation), ("test", test))}
    comparisons = {
        f"One context held out, the {split} contexts": tuple(
            compare(context, "modes", rival, cells=cells[split],
                    resamples=cfg.bootstrap_resamples)
            for rival in ("retrieval_first", "graphical_model_first"))
        for split in ("validation", "test")}
    comparisons["One robot held out, every context of the robot"] = tuple(
        compare(robot_rows, "modes", rival, resamples=cfg.bootstrap_resamples)
        for rival in ("retrieval_first", "graphical_model_first"))
    sample_rows = [r for r in rows if r["study"] == "in_sample"]
    in_sample_effect = compare(sample_rows, "modes", "graphical_model_first",
                               resamples=cfg.bootstrap_resamples).across
    sample = (*in_sample_table(sample_rows), in_sample_effect)
    over_paper = comparisons["One context held out, the validation contexts"][1].across
    summary = {"chosen_design": chosen, "validation_scores": scores,
               "in_sample": sample[1] | {"graphical_model_first": in_sample_effect.to_dict()},
               "default": "modes" if over_paper.mean > 0 else "paper",
               **{title: {c.rival: c.across.to_dict() for c in pair}
                  for title, pair in comparisons.items()}}
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    atomic_write_text(out / "report.md", report(cfg, record, chosen, scores, sample,
                                                comparisons))
    log.info(f"chosen {chosen}; in sample {sample[1]}; wrote {out}")


if __name__ == "__main__":
    main()
