"""What a damaged robot can walk at all: the GA from scratch on it, with the library's budget.

    python scripts/damage_ga.py                                   # conf/damage_ga.yaml
    python scripts/damage_ga.py 'cells=[normal_LM_missing]' out=/tmp/ga
    python scripts/damage_ga.py report_only=true                  # report.md again

The adaptation study (``dcgait adapt-study``) measures a damaged robot's gait against the
intact robot's best: a recovered fraction of 0.9 asks the damaged robot to walk 90 % as well
as the intact one. Whether such a gait exists for this CPG, robot and reward is what this
measures: for each cell (a condition of the damage set on a preset), the GA that builds the
library (``ga``, seed ``ga_seed`` + the cell's place in ``cells``) runs on the damaged robot,
checkpointed in ``out/ga`` (resumable), and its gait is judged on the adaptation study's own
fresh seeds (``fresh_seed`` + i), so its median sits beside the arms' on the same rollouts.

Writes into ``out``: ``report.json`` (per cell the GA's reward, its fresh rewards and
median; the adaptation study's report sets the median beside its arms, ``ga_ceilings`` in
``conf/adapt_study.yaml``), ``report.md`` (the fresh medians as fractions of the study's intact
references, from ``study_checkpoint``) and ``provenance.json``.
"""

from __future__ import annotations

import json
import logging
import statistics
import time
from pathlib import Path

import hydra
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from scipy.stats import bootstrap

from dcgait._io import atomic_write_text
from dcgait.ga import GAConfig
from dcgait.jobs._cli import evaluator, exit_on_user_error, sim_config
from dcgait.plans import learn_example
from dcgait.provenance import provenance
from dcgait.robot import damage_set
from dcgait.sim import Terrain

log = logging.getLogger("dcgait.damage_ga")


def run_cells(cfg: DictConfig, out: Path) -> tuple[list[dict], bool]:
    """The GA on every cell not yet in ``out/report.json``, each judged on the fresh seeds.

    Returns:
        the rows of ``cfg.cells`` and whether this call ran any.
    """
    robots = dict(damage_set(cfg.damage_set))
    unknown = [c for c in cfg.cells if c not in robots]
    if unknown:
        raise ValueError(f"cells: no cell {unknown[0]!r} in damage set {cfg.damage_set} "
                         f"(names are <preset>_<condition>, e.g. normal_LM_missing)")
    if not (isinstance(cfg.fresh_rollouts, int) and cfg.fresh_rollouts >= 2):
        raise ValueError(f"fresh_rollouts={cfg.fresh_rollouts!r}: need an integer >= 2")
    try:
        ga = GAConfig(**OmegaConf.to_container(cfg.ga, resolve=True))
    except (TypeError, ValueError) as e:
        raise ValueError(f"ga: {e}") from None
    path = out / "report.json"
    done = {r["condition"]: r for r in json.loads(path.read_text())["damage"]["conditions"]} \
        if path.is_file() else {}
    before = len(done)
    seeds = [cfg.fresh_seed + i for i in range(cfg.fresh_rollouts)]
    world = Terrain()
    (out / "ga").mkdir(parents=True, exist_ok=True)
    with evaluator(cfg, sim_config(cfg)) as ev:
        for i, name in enumerate(cfg.cells):
            if name in done:
                continue
            started = time.monotonic()
            example = learn_example(robots[name], world, ga, cfg.ga_seed + i, ev,
                                    checkpoint=out / "ga" / f"{name}.pt", progress=False)
            params = example.params_tensor().to(torch.float64)
            fresh = ev.evaluate(robots[name], world, params.expand(len(seeds), -1), seeds)
            done[name] = {"condition": name, "ga_reward": float(example.reward),
                          "ga_seed": cfg.ga_seed + i, "params": params.tolist(),
                          "fresh_rewards": [r.reward for r in fresh],
                          "fresh_y_dist": [r.y_dist for r in fresh],
                          "fresh_median": statistics.median(r.reward for r in fresh),
                          "seconds": time.monotonic() - started}
            _save(path, cfg, done)
            log.info(f"{name}: GA reward {example.reward:.3f}, fresh median "
                     f"{done[name]['fresh_median']:.3f} ({done[name]['seconds']:.0f} s)")
    return [done[n] for n in cfg.cells if n in done], len(done) > before


def _save(path: Path, cfg: DictConfig, done: dict) -> None:
    order = [n for n in cfg.cells if n in done] + [n for n in done if n not in cfg.cells]
    atomic_write_text(path, json.dumps({"damage": {"conditions": [done[n] for n in order]}},
                                       indent=1) + "\n")


def report(cfg: DictConfig, rows: list[dict], record: dict) -> str:
    """The markdown report; every number from ``rows`` and the study's checkpoint."""
    study = Path(cfg.study_checkpoint)
    refs = json.loads(study.read_text())["references"] if study.is_file() else {}
    # a cell is <preset>_<condition>, its preset one of the damage set's robots
    presets = {name: next(p for p in refs if name.startswith(p + "_")) for name, _ in
               damage_set(cfg.damage_set) if any(name.startswith(p + "_") for p in refs)}
    lines = ["# The GA from scratch on damaged robots", "",
             f"Code git {record['git_revision']}; {record['date']}. Generated by "
             "`scripts/damage_ga.py`; nothing is typed by hand.", "",
             f"Each cell's gait is the GA's ({dict(cfg.ga)}; `conf/ga/default.yaml` is the "
             f"library's budget) on the damaged robot on flat ground, judged on "
             f"{cfg.fresh_rollouts} fresh rollouts on the adaptation study's seeds "
             f"({cfg.fresh_seed}+). Fraction: that median over "
             "the intact robot's best gait's fresh median (the adaptation study's reference, "
             f"`{study.name}`); the recovered fraction the study asks of adaptation is the "
             "same ratio.", "",
             "| cell | GA's own reward | fresh median (reward) | fresh forward (m) | "
             "intact reference | fraction |", "|---|---|---|---|---|---|"]
    fractions = []
    for r in rows:
        ref = refs.get(presets.get(r["condition"], ""), {}).get("fresh_median")
        fraction = r["fresh_median"] / ref if ref else None
        if fraction is not None:
            fractions.append(fraction)
        lines.append(f"| {r['condition']} | {r['ga_reward']:.3f} | {r['fresh_median']:.3f} | "
                     f"{statistics.median(r['fresh_y_dist']):.3f} | "
                     + (f"{ref:.3f} | {fraction:.2f} |" if ref else "— | — |"))
    if fractions:
        ci = (bootstrap((fractions,), np.median, confidence_level=0.95, n_resamples=9999,
                        method="percentile", random_state=0).confidence_interval
              if len(fractions) > 1 else None)
        lines += ["", f"Median fraction over the {len(fractions)} cells: "
                  f"{statistics.median(fractions):.2f}"
                  + (f" [{ci.low:.2f}, {ci.high:.2f}] (percentile bootstrap 95 % CI over cells)"
                     if ci else "") + "; at 0.9 or more in "
                  f"{sum(f >= 0.9 for f in fractions)}, at 0.75 or more in "
                  f"{sum(f >= 0.75 for f in fractions)}. GA time: "
                  f"{sum(r['seconds'] for r in rows) / 60:.0f} min."]
    return "\n".join(lines) + "\n"


@hydra.main(config_path="../dcgait/conf", config_name="damage_ga", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    record_path = out / "provenance.json"
    if cfg.report_only:
        if not (out / "report.json").is_file() or not record_path.is_file():
            raise FileNotFoundError(f"report_only: no {out}/report.json or provenance.json; "
                                    "run the script into out first")
        record = json.loads(record_path.read_text())
        rows = json.loads((out / "report.json").read_text())["damage"]["conditions"]
    else:
        record = provenance(OmegaConf.to_container(cfg, resolve=True), cfg.ga_seed)
        rows, ran = run_cells(cfg, out)
        if ran or not record_path.is_file():  # the code of the last invocation that ran cells
            atomic_write_text(record_path, json.dumps(record, indent=1) + "\n")
        else:
            record = json.loads(record_path.read_text())
    # the settings of the run that wrote the record (report_only: not the command line's), the
    # study's references read from where this checkout keeps them
    run = OmegaConf.merge(record["config"], {"study_checkpoint": cfg.study_checkpoint})
    atomic_write_text(out / "report.md", report(run, rows, record))
    log.info(f"wrote {out}/report.md" + ("" if cfg.report_only else ", report.json"))


if __name__ == "__main__":
    main()
