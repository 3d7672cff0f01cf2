"""A repertoire's figure and numbers: what its build reached, and its gaits on fresh rollouts.

    python scripts/repertoire_report.py robot=normal evaluator=serial
    python scripts/repertoire_report.py robot=tall judge=false      # figure and build only

Writes ``<out>/repertoire_<robot>.png`` (the elites by the two tripods' duty factors,
coloured by reward; the best reward per mean number of feet on the ground) and
``<out>/report_<robot>.json`` / ``.md``: coverage, QD-score, rollouts and wall time from the
file's own build record; with ``judge``, the best elite (the ``choose_from`` of the highest
build reward, re-rolled on ``choice_rollouts`` choice seeds) and the library's best
flat-ground gait for the robot on the same ``fresh_rollouts`` fresh seeds (mean paired
difference, bootstrap CI, Wilcoxon), and how many of the ``walk_candidates`` elites of the
highest build reward walk ``walk_distance`` m forward (median ``y_dist`` of
``walk_rollouts`` fresh rollouts). Every seed is from :func:`dcgait.repertoire.fresh_seeds`,
which no build uses.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import hydra
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from dcgait._io import atomic_write, atomic_write_text
from dcgait.cpg import TRIPODS
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config, terrain
from dcgait.library import BehaviorLibrary
from dcgait.provenance import provenance
from dcgait.repertoire import Repertoire, fresh_seeds
from dcgait.robot import Morphology, damage_set
from dcgait.studies.damage_ceiling import CeilingConfig, ceiling_markdown, damage_ceiling
from dcgait.studies.stats import effect

log = logging.getLogger("dcgait.repertoire-report")
#: where each judging part draws its fresh seeds (offsets of fresh_seeds)
JUDGE, CHOICE, WALK = 0, 1000, 2000


def figure(rep: Repertoire, path: Path) -> None:
    """Left: each elite at its two tripods' mean duty factors, coloured by reward. Right: the
    best reward per mean number of feet on the ground (the sum of the duty factors, 0.25
    bins)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d, r = rep.descriptors.numpy(), rep.rewards.numpy()
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2))
    dots = left.scatter(d[:, list(TRIPODS[0])].mean(1), d[:, list(TRIPODS[1])].mean(1), c=r,
                        s=6, cmap="viridis")
    left.set(xlabel="duty factor, tripod LF LB RM", ylabel="duty factor, tripod LM RF RB",
             xlim=(0, 1), ylim=(0, 1), title=f"{rep.robot}: {len(rep)} elites")
    fig.colorbar(dots, ax=left, label="reward (median of its rollouts)")
    feet = d.sum(1)
    bins = np.arange(0, 6.25, 0.25)
    which = np.digitize(feet, bins) - 1
    best = [r[which == b].max() if (which == b).any() else np.nan for b in range(len(bins))]
    right.bar(bins + 0.125, best, width=0.23)
    right.set(xlabel="mean feet on the ground (sum of duty factors)",
              ylabel="best reward", title="best reward by support", xlim=(0, 6))
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)


def library_gait(library: BehaviorLibrary, robot: str):
    """The library's flat-ground example of ``robot`` with the highest reward."""
    flat = [e for e in library if e.morphology.name == robot and e.obstacle_height == 0.0]
    if not flat:
        raise ValueError(f"library: no flat-ground gait for robot {robot}")
    return max(flat, key=lambda e: e.reward)


def judge(rep: Repertoire, cfg: DictConfig, ev) -> dict:
    """The best elite against the library's gait, and the count of walkers (fresh seeds)."""
    robot, world = Morphology(**OmegaConf.to_container(cfg.robot, resolve=True)), terrain(cfg)
    if robot.name != rep.robot:
        raise ValueError(f"robot={robot.name}: the repertoire {cfg.path} is the "
                         f"{rep.robot} robot's")
    top = rep.best(cfg.choose_from)
    seeds = fresh_seeds(cfg.choice_rollouts, CHOICE)
    n = len(seeds)
    choice, _ = ev.evaluate_descriptors(robot, world, rep.params[top].repeat_interleave(n, 0),
                                        seeds * len(top))
    medians = choice.reshape(-1, n).median(dim=1).values
    chosen = int(top[int(medians.argmax())])
    example = library_gait(BehaviorLibrary.load(cfg.library), rep.robot)
    library_choice, _ = ev.evaluate_descriptors(
        robot, world, torch.tensor([example.params], dtype=torch.float64).repeat(n, 1), seeds)
    elite_is_reference = bool(medians.max() >= library_choice.median())
    seeds = fresh_seeds(cfg.fresh_rollouts, JUDGE)
    pair = torch.stack([rep.params[chosen], torch.tensor(example.params, dtype=torch.float64)])
    fresh, _ = ev.evaluate_descriptors(robot, world, pair.repeat_interleave(len(seeds), 0),
                                       seeds * 2)
    fresh = fresh.reshape(2, -1).numpy()
    walkers = rep.best(cfg.walk_candidates)
    seeds = fresh_seeds(cfg.walk_rollouts, WALK)
    results = ev.evaluate(robot, world, rep.params[walkers].repeat_interleave(len(seeds), 0),
                          seeds * len(walkers))
    forward = np.median(np.array([res.y_dist for res in results]).reshape(len(walkers), -1),
                        axis=1)
    return {"best_elite": {"index": chosen, "build_reward": float(rep.rewards[chosen]),
                           "build_rollouts": int(rep.rollouts[chosen]),
                           "choice_median": float(medians.max()),
                           "fresh_median": float(np.median(fresh[0])),
                           "descriptor": rep.descriptors[chosen].tolist()},
            "library_gait": {"id": example.id, "library_reward": float(example.reward),
                             "choice_median": float(library_choice.median()),
                             "fresh_median": float(np.median(fresh[1]))},
            # the pre-damage gait of the damage ceiling: the better of the two on the choice
            # seeds (the fresh ones judge, they do not choose)
            "reference": {"label": f"repertoire elite {chosen}" if elite_is_reference
                          else example.id, "params": pair[0 if elite_is_reference else 1].tolist(),
                          "fresh_median": float(np.median(fresh[0 if elite_is_reference else 1]))},
            "elite_minus_library": effect(fresh[0] - fresh[1]).to_dict(),
            "fresh_seeds": [fresh_seeds(cfg.fresh_rollouts, JUDGE)[0], cfg.fresh_rollouts],
            "walkers": {"candidates": len(walkers), "rollouts": cfg.walk_rollouts,
                        "distance": cfg.walk_distance,
                        "count": int((forward >= cfg.walk_distance).sum())}}


def damage(rep: Repertoire, cfg: DictConfig, ev, report: dict) -> str:
    """The damage ceiling of :mod:`dcgait.studies.damage_ceiling` on the damage set's
    conditions of this robot; its records go into ``report["damage"]``, its section is
    returned."""
    settings = {k: v for k, v in OmegaConf.to_container(cfg.damage, resolve=True).items()
                if k not in ("set", "checkpoint")}
    ceiling = CeilingConfig(**settings)
    preset = Morphology.preset(rep.robot)
    conditions = [(name, robot) for name, robot in damage_set(cfg.damage.set)
                  if (robot.coxa, robot.femur, robot.tibia)
                  == (preset.coxa, preset.femur, preset.tibia)]
    if not conditions:
        raise ValueError(f"damage.set={cfg.damage.set}: no condition on the {rep.robot} robot")
    ref = report["judged"]["reference"]
    records = damage_ceiling(rep, torch.tensor(ref["params"], dtype=torch.float64),
                             ref["fresh_median"], conditions, ev, terrain(cfg), ceiling,
                             Path(cfg.damage.checkpoint))
    report["damage"] = {"set": cfg.damage.set, "config": settings, "reference": ref["label"],
                        "conditions": records}
    return ceiling_markdown(records, ref["fresh_median"], ref["label"], ceiling)


def markdown(report: dict) -> str:
    b = report["build"]
    lines = [f"# Repertoire: {b['morphology']} robot, obstacle height {b['obstacle_height']}",
             "", f"- elites: {b['elites']} of {b['cells']} cells (coverage {b['coverage']:.3f})",
             f"- QD-score: {b['qd_score']:.1f} (offset {report['qd_score_offset']})",
             f"- best / mean elite reward (build): {b['best_reward']:.3f} / "
             f"{b['mean_reward']:.3f}",
             f"- rollouts: {b['rollouts_spent']:,} of a {b['budget']:,} budget "
             f"({'finished' if b['finished'] else 'not finished: resumable'}), "
             f"{b['iterations']} iterations, {b['wall_s'] / 60:.1f} min wall"]
    if "judged" in report:
        j = report["judged"]
        e, d = j["elite_minus_library"], j["best_elite"]
        lines += [f"- best elite (of the top {report['choose_from']} re-rolled on "
                  f"{report['choice_rollouts']} choice seeds): fresh "
                  f"{report['fresh_rollouts']}-rollout median "
                  f"{d['fresh_median']:.3f} (build reward {d['build_reward']:.3f} on "
                  f"{d['build_rollouts']} rollouts)",
                  f"- library's best flat-ground gait {j['library_gait']['id']}: fresh median "
                  f"{j['library_gait']['fresh_median']:.3f}",
                  f"- elite - library, paired on the same fresh seeds: {e['mean']:+.3f} "
                  f"[{e['low']:+.3f}, {e['high']:+.3f}] (MDE {e['mde']:.3f}), "
                  f"Wilcoxon p {e['p']:.3g}",
                  f"- walkers: {j['walkers']['count']} of the {j['walkers']['candidates']} "
                  f"elites of the highest build reward walk >= {j['walkers']['distance']} m "
                  f"forward (median of {j['walkers']['rollouts']} fresh rollouts)"]
    return "\n".join(lines) + "\n"


@hydra.main(config_path="../dcgait/conf", config_name="repertoire_report", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    rep = Repertoire.load(cfg.path)
    out = Path(cfg.out)
    figure(rep, out / f"repertoire_{rep.robot}.png")
    report = {"path": str(cfg.path), "build": rep.provenance["build"],
              "qd_score_offset": rep.provenance["repertoire"]["qd_score_offset"],
              "repertoire_provenance": {k: rep.provenance.get(k)
                                        for k in ("git_revision", "date", "seed")},
              **{k: cfg[k] for k in ("choose_from", "choice_rollouts", "fresh_rollouts")},
              "provenance": provenance(OmegaConf.to_container(cfg, resolve=True))}
    text = None
    if cfg.judge:
        with evaluator(cfg, sim_config(cfg)) as ev:
            report["judged"] = judge(rep, cfg, ev)
            text = markdown(report)
            if cfg.damage.set:
                text += "\n" + damage(rep, cfg, ev, report)
    atomic_write_text(out / f"report_{rep.robot}.json", json.dumps(report, indent=1) + "\n")
    atomic_write_text(out / f"report_{rep.robot}.md", text or markdown(report))
    log.info(text or markdown(report))


if __name__ == "__main__":
    main()
