"""Every claim the README and ``docs/results.md`` make, generated from the committed runs.

Each study's claim is one :func:`~dcgait.studies.stats.compare` of its model against each
rival across the study's cells (the mean of the cells' paired effects, its bootstrap CI, the
Wilcoxon p across cells and the MDE), and its sentence takes its direction from the CI. The
variant of a held-out study that is *the* model is the one with the highest effect against
retrieval on the validation cells; the test cells judge it.

:func:`claims` reads a results folder laid out as ``results/`` is and returns the markdown
blocks; ``python scripts/results_tables.py --write`` puts them between the
``<!-- claims:NAME -->`` / ``<!-- /claims:NAME -->`` markers of the README, ``docs/results.md``
and each study's ``report.md`` (:func:`refresh`; ``dcgait reproduce`` does the same for its
own reports), and a test checks that they are still what it prints.
"""

from __future__ import annotations

import csv
import itertools
import json
import re
import statistics
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..robot import PRESETS, Morphology
from .adapt_transfer import TransferStudyConfig, drawn_robots
from .held_out import HELD_OUT_VARIANTS
from .stats import Comparison, Effect, compare, effect, effects_section

#: the rivals every study's model is judged against, as the tables name them
RIVALS = {"random": "random", "retrieval": "retrieval", "context_free": "context-free",
          "ga": "GA"}
NAMES = {"graphical_model": "the model (its beams)",
         "gm_expanded": "the expanded model (its beams)",
         "transfer": "the transfer ranker", **RIVALS,
         "graphical_model_modes": "the model's ranking of library gaits (grid)",
         "graphical_model_gaits": "the model's ranking of library gaits (as built)",
         "graphical_model_refined": "the model's ranking, refined",
         "intact": "the intact robot's gait", "every_gait": "every library gait, chosen on "
         "the protocol's rollouts", "best_gait_fresh": "the best library gait on the judging "
         "rollouts"}


def read_rows(path: Path) -> list[dict]:
    """A study's rollout CSV, rewards and heights as floats, seeds as ints."""
    with Path(path).open() as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["height"], r["reward"], r["seed"] = float(r["height"]), float(r["reward"]), \
            int(r["seed"])
    return rows


@dataclass(frozen=True)
class Study:
    """One held-out kind: its name, its model and the comparisons that judge it."""

    name: str
    model: str
    comparisons: list[Comparison]
    source: str


def _study(name: str, rows: list[dict], model: str, source: str, cells=None,
           rivals=tuple(RIVALS)) -> Study | None:
    found = [c for r in rivals if (c := compare(rows, model, r, cells=cells)) is not None]
    return Study(name, model, found, source) if found else None


def _cells(rows: list[dict], **match) -> list[tuple]:
    return sorted({(r["robot"], r["height"]) for r in rows
                   if all(r.get(k) == v for k, v in match.items())})


def choose_variant(rows: list[dict], variants=HELD_OUT_VARIANTS, rival: str = "retrieval"
                   ) -> tuple[str, dict[str, float]]:
    """The variant of highest effect against ``rival`` across the validation cells (the
    first among equals; the first when there are none), and every variant's effect."""
    cells = _cells(rows, split="validation")
    scores = {}
    for v in variants:
        c = compare(rows, v, rival, cells=cells) if cells else None
        scores[v] = c.across.mean if c else float("-inf")
    return max(variants, key=lambda v: scores[v]), scores


#: where each held-out kind's rollouts lie in the committed ``results/`` and in the folder of
#: one ``dcgait reproduce`` run
LAYOUTS = {
    "committed": {"paper": "paper/rollouts.csv", "heights": "missing_heights/rollouts.csv",
                  "contexts": "held_out_gaits/held_out_rollouts.csv",
                  "robots": "paper/generalization.csv", "ceiling": "library_ceiling",
                  "beyond": "beyond/beyond_rollouts.csv"},
    "run": {"paper": "rollouts.csv", "heights": "missing_heights/rollouts.csv",
            "contexts": "held_out_rollouts.csv", "robots": "generalization.csv",
            "ceiling": "library_ceiling", "beyond": "beyond_rollouts.csv"},
}


def layout(root: Path) -> dict[str, Path]:
    """The paths of :data:`LAYOUTS` under ``root``: the committed layout when ``root`` holds
    a ``paper/`` or ``beyond/`` folder, else one run's."""
    root = Path(root)
    committed = (root / "paper").is_dir() or (root / "beyond").is_dir()
    return {k: root / v for k, v in LAYOUTS["committed" if committed else "run"].items()}


def studies(root: Path) -> list[Study]:
    """Every held-out kind found under ``root`` (:func:`layout`), in the claims' order."""
    paths = layout(root)

    def source(key: str, name: str = "") -> str:
        return str((paths[key] / name) if name else paths[key])

    out: list[Study | None] = []
    if paths["paper"].is_file():
        paper = read_rows(paths["paper"])
        for robot in dict.fromkeys(r["robot"] for r in paper):
            out.append(_study(f"Figs. 5-6, {robot} robot", paper, "graphical_model",
                              source("paper"), _cells(paper, robot=robot)))
    if paths["heights"].is_file():
        out.append(_study("heights the library lacks", read_rows(paths["heights"]),
                          "graphical_model", source("heights")))
    if paths["contexts"].is_file():
        held = read_rows(paths["contexts"])
        pick, _ = choose_variant(held)
        out.append(_study("contexts held out, test", held, pick, source("contexts"),
                          _cells(held, split="test")))
    if paths["robots"].is_file():
        out.append(_study("robots held out", read_rows(paths["robots"]), "graphical_model",
                          source("robots")))
    ceiling = paths["ceiling"]
    if (ceiling / "ceiling_rollouts.csv").is_file():
        split = {(r["robot"], r["height"]): r["split"]
                 for r in read_rows(ceiling / "ceiling_rollouts.csv")}
        for kind, name in (("contexts", "contexts held out, test"),
                           ("heights", "heights the library lacks"),
                           ("robots", "robots held out")):
            path = ceiling / f"transfer_held_out_{kind}.csv"
            if path.is_file():
                rows = read_rows(path)
                cells = [c for c in _cells(rows) if kind != "contexts" or split[c] == "test"]
                out.append(_study(f"{name}, transfer ranker", rows, "transfer", str(path),
                                  cells))
    if paths["beyond"].is_file():
        beyond = read_rows(paths["beyond"])
        for case, name in (("unseen", "robots no library holds"),
                           ("damaged", "a failed joint")):
            mine = [r for r in beyond if r["case"] == case]
            rivals = (("intact",) if case == "damaged" else ()) + tuple(RIVALS)
            out.append(_study(name, mine, "gm_expanded", source("beyond"), rivals=rivals))
    return [s for s in out if s is not None]


def _fmt(e) -> str:
    mde = f"{e.mde:.2f}" if np.isfinite(e.mde) else "–"
    return f"{e.mean:+.3f} {e.ci()} ({mde})"


def summary_table(found: list[Study]) -> list[str]:
    """The summary table: per study, the model's effect against each rival across cells."""
    lines = ["| held out (cells) | model | " + " | ".join(f"vs {v}" for v in RIVALS.values())
             + " |", "|---" * (2 + len(RIVALS)) + "|"]
    for s in found:
        by = {c.rival: c for c in s.comparisons}
        n = max(c.across.n for c in s.comparisons)
        lines.append(f"| {s.name} ({n}) | {NAMES.get(s.model, s.model)} | " + " | ".join(
            _fmt(by[r].across) if r in by else "–" for r in RIVALS) + " |")
    return lines


def sentence(s: Study, c: Comparison) -> str:
    """One claim, its direction read from the CI across cells."""
    a = c.across
    return (f"{s.name[0].upper()}{s.name[1:]} ({a.n} cells): {NAMES.get(s.model, s.model)} "
            f"{a.verdict()} {NAMES.get(c.rival, c.rival)}: {a.text()}, Wilcoxon across "
            f"cells p = {a.p:.2g}, higher in {a.higher} of {a.n} cells, lower in {a.lower}.")


def anova_sentences(path: Path) -> list[str]:
    """The ANOVA over the model and random per robot of a Figs. 5-6 ``rollouts.csv``, with
    the direction and size beside it (an ANOVA says that methods differ, never which is
    better)."""
    from .stats import anova

    rows = read_rows(path)
    for r in rows:
        r["chosen"] = r["chosen"] == "True"
    lines = []
    for robot in dict.fromkeys(r["robot"] for r in rows):
        if len({r["height"] for r in rows if r["robot"] == robot}) < 2:
            continue
        table = anova(rows, robot, ("graphical_model", "random"), phase="fresh")
        p_method = float(table.loc["C(method)", "PR(>F)"])
        p_inter = float(table.loc["C(method):C(height)", "PR(>F)"])
        pooled = compare(rows, "graphical_model", "random", cells=_cells(rows, robot=robot))
        e = pooled.pooled
        lines.append(
            f"- **{robot} robot, the model against random** (the paper: the model beats random): "
            f"ANOVA over the two, method p = {p_method:.2g}, method × height p = {p_inter:.2g}; "
            f"paired over all {e.n} fresh rollouts the model {e.verdict()} random, "
            f"{e.text()} (Wilcoxon p = {e.p:.2g}); across its {pooled.across.n} heights "
            f"{pooled.across.text()}.")
    return lines


def crossfit_ceiling(rows: list[dict], retrieval_kept: dict[tuple, int], half: int | None = None
                     ) -> dict[tuple, tuple[float, float]]:
    """The library's headroom over retrieval, cross-fitted, per held-out context.

    For each split of the fresh seeds into halves A and B (all of them), the gait of highest
    median on A is scored against retrieval's kept gait on B (mean paired difference); the
    cell's headroom is the mean over splits. Beside it, the in-sample figure: the gait of
    highest median on all the fresh seeds, scored on the same seeds (optimistic).

    Args:
        rows: ``ceiling_rollouts.csv``'s rows.
        retrieval_kept: (robot, height) to retrieval's kept ``candidate``.

    Returns:
        (robot, height) to (cross-fitted headroom, in-sample headroom).
    """
    fresh: dict[tuple, dict[int, dict[int, float]]] = {}
    for r in rows:
        if r["phase"] == "fresh" and int(r["candidate"]) >= 0:
            fresh.setdefault((r["robot"], r["height"]), {}).setdefault(
                int(r["candidate"]), {})[r["seed"]] = r["reward"]
    out = {}
    for cell, gaits in sorted(fresh.items()):
        order = sorted(gaits)
        seeds = sorted(gaits[order[0]])
        table = np.array([[gaits[g][s] for s in seeds] for g in order])  # G x S
        base = table[order.index(retrieval_kept[cell])]
        k = half or len(seeds) // 2
        gains = []
        for a in itertools.combinations(range(len(seeds)), k):
            b = [s for s in range(len(seeds)) if s not in a]
            pick = int(np.argmax(np.median(table[:, list(a)], axis=1)))
            gains.append(float(np.mean(table[pick, b] - base[b])))
        best = int(np.argmax(np.median(table, axis=1)))
        out[cell] = (float(np.mean(gains)), float(np.mean(table[best] - base)))
    return out


def ceiling_lines(path: Path) -> list[str]:
    """The library-ceiling section of a ``ceiling_rollouts.csv``: every library gait on each
    held-out context (:func:`~dcgait.studies.reports.ceiling_report`), then the headroom of
    the library over retrieval per split, cross-fitted (:func:`crossfit_ceiling`), with its
    CI across contexts."""
    from .ceiling import ceiling_choices, ceiling_tests
    from .reports import ceiling_report

    raw = read_rows(path)
    for r in raw:
        r["candidate"] = int(r["candidate"])
        r["retrieval"], r["graphical_model_gaits"] = int(r["retrieval"]), \
            int(r["graphical_model_gaits"])
    split = {(r["robot"], r["height"]): r["split"] for r in raw}
    kept = ceiling_choices(raw)
    retrieval = {(r["robot"], r["height"]): r["candidate"] for r in kept
                 if r["method"] == "retrieval"}
    headroom = crossfit_ceiling(raw, retrieval)
    seeds = len({r["seed"] for r in raw if r["phase"] == "fresh"})
    lines = [*ceiling_report(kept, ceiling_tests(kept), split),
             "### The headroom, cross-fitted", "",
             f"Which library gait is best for a context, chosen on {seeds // 2} of its "
             f"{seeds} fresh seeds and scored against retrieval's kept gait on the other "
             f"{seeds - seeds // 2}, averaged over every such split: what choosing the best "
             "library gait could add out of sample. Beside it, the same choice scored on the "
             "seeds it was made on (optimistic), and choosing among every gait on the "
             "protocol's rollouts. Effects across contexts, 95 % bootstrap CI, (MDE):", "",
             "| contexts | cross-fitted headroom over retrieval | in-sample (optimistic) | "
             "every gait, chosen on the protocol's rollouts | contexts above 0 (cross-fitted) |",
             "|---|---|---|---|---|"]
    for part in ("validation", "test"):
        cells = [c for c in headroom if split[c] == part]
        if not cells:
            continue
        cross = effect([headroom[c][0] for c in cells])
        optimistic = effect([headroom[c][1] for c in cells])
        every = compare(kept, "every_gait", "retrieval", cells=cells).across
        lines.append(f"| {part} ({len(cells)}) | {_fmt(cross)} | {_fmt(optimistic)} | "
                     f"{_fmt(every)} | {cross.higher} of {len(cells)} |")
    return lines + [""]


def library_lines(report: Path) -> list[str]:
    """The stored ``reward`` of the library's entries against fresh medians, as
    ``dcgait report`` measured them (its markdown table)."""
    text = Path(report).read_text()
    match = re.search(r"stored reward minus fresh median: ([+-][0-9.]+) \[([+-][0-9.]+), "
                      r"([+-][0-9.]+)\]", text)
    return [f"The library's stored `reward` minus a fresh 8-rollout median on seeds no GA run "
            f"or re-selection saw: mean {match.group(1)} [{match.group(2)}, {match.group(3)}] "
            f"over the entries (`results/library_report/library_report.md`)."] if match else []


def section(path: Path, heading: str) -> list[str]:
    """The lines of a markdown file's section under ``heading``, up to the next heading of
    the same or a higher level (the heading itself left out)."""
    lines = path.read_text().splitlines()
    if heading not in lines:
        return []
    start = lines.index(heading) + 1
    level = heading.split(" ")[0]
    end = next((i for i in range(start, len(lines)) if lines[i].startswith("#") and
                len(lines[i].split(" ")[0]) <= len(level)), len(lines))
    return lines[start:end] + [""] if end > start else []


def claims(root: Path) -> dict[str, list[str]]:
    """The generated blocks under ``root`` (:func:`layout`), by marker name: ``summary``
    (the summary table and claim sentences of docs/results.md), ``ceiling`` (the ceiling
    section with the cross-fitted headroom) and ``headroom`` (its table alone), ``shrunk``
    (the table of
    ``paper_shrunk/``, the shrunk model's run), ``repertoire`` (the MAP-Elites maps'
    reports), ``adapt`` (the adaptation study's summary), ``adapt_transfer`` (its summary on
    unseen robots), ``adapt_heights`` (on presets at heights the library lacks),
    ``adapt_transfer_more`` (its second run, more robots), ``adapt_transfer_pooled`` (its
    runs pooled, ``scripts/pool_transfer.py``),
    ``adapt_designs`` (its designs'
    validation scores), ``damage_prior`` (``adapt/damage_prior.md``), ``damage_ga`` (the GA
    from scratch on damaged robots, ``damage_ga/report.md``), ``modes`` (the verdicts
    of ``modes/report.md``), ``infer`` (``dcgait infer`` against the nearest library gait,
    ``infer/`` and ``infer/paper_model/``), ``adapt_job`` (``dcgait adapt``'s runs in
    ``adapt_job/``) and, per study folder,
    ``effects:<folder>``
    (its report's section of effects per cell and across cells, with MDEs)."""
    root, paths = Path(root), layout(root)
    found = studies(root)
    lines = ["Effect of the model against each rival across the held-out kind's cells: the "
             "mean of the cells' mean paired differences on fresh seeds, its 95 % bootstrap "
             "CI over cells, and in brackets the minimum detectable effect (80 % power, "
             "α = 0.05) of a test across those cells.", "", *summary_table(found), ""]
    lines += [f"- {sentence(s, c)}" for s in found for c in s.comparisons
              if c.rival in ("retrieval", "random", "intact")]
    if paths["paper"].is_file():
        lines += ["", *anova_sentences(paths["paper"])]
    library = root / "library_report/library_report.md"
    if library.is_file():
        lines += ["", *library_lines(library)]
    blocks = {"summary": lines}
    if (paths["ceiling"] / "ceiling_rollouts.csv").is_file():
        blocks["ceiling"] = ceiling_lines(paths["ceiling"] / "ceiling_rollouts.csv")
        # the cross-fitted table alone, for the documents that quote it
        start = blocks["ceiling"].index("### The headroom, cross-fitted")
        blocks["headroom"] = blocks["ceiling"][start + 2:]
    maps = sorted((root / "repertoire").glob("report_*.md"))
    if maps:  # the repertoires' own reports (scripts/repertoire_report.py), quoted whole
        blocks["repertoire"] = [f"**{line[2:]}**" if line.startswith("# ") else line
                                for path in maps
                                for line in path.read_text().strip().splitlines() + [""]]
    reports = [json.loads(path.read_text()) for path in
               sorted((root / "repertoire").glob("report_*.json"))]
    judged = [d for d in reports if "judged" in d]
    if judged:  # the maps side by side
        blocks["maps"] = map_lines(judged)
    damaged = [d for d in reports if "damage" in d]
    if damaged:  # the damage ceilings of the same reports, one row per robot and kind
        blocks["damage"] = damage_lines(damaged)
    adapted = root / "adapt" / "readme.md"
    if adapted.is_file():  # the adaptation study's own summary (dcgait.studies.adapt_report)
        blocks["adapt"] = adapted.read_text().strip().splitlines() + [""]
    transfer = root / "adapt_transfer" / "readme.md"
    if transfer.is_file():  # the same on unseen robots (dcgait.studies.adapt_transfer_report)
        blocks["adapt_transfer"] = transfer.read_text().strip().splitlines() + [""]
    # new heights; a second run of unseen robots; the runs pooled; the damage set at 32 trials
    for name in ("adapt_heights", "adapt_transfer_more", "adapt_transfer_pooled", "adapt_long"):
        if (root / name / "readme.md").is_file():
            blocks[name] = (root / name / "readme.md").read_text().strip().splitlines() + [""]
    report = root / "adapt" / "report.md"
    if report.is_file():  # its designs scored on the validation cells, quoted whole
        blocks["adapt_designs"] = section(report, "### Validation: dcgait's design")
    ga = root / "damage_ga" / "report.md"
    if ga.is_file():  # scripts/damage_ga.py: its table and summary, without title and setup
        lines = ga.read_text().strip().splitlines()
        table = next(i for i, line in enumerate(lines) if line.startswith("| cell"))
        blocks["damage_ga"] = [*lines[table:], ""]
    prior = root / "adapt" / "damage_prior.md"
    if prior.is_file():  # scripts/damage_prior_report.py without its title
        blocks["damage_prior"] = [f"**{line[3:]}**" if line.startswith("## ") else line
                                  for line in prior.read_text().strip().splitlines()[2:]]
        blocks["damage_prior"].append("")
    modes = root / "modes" / "report.md"
    if modes.is_file():  # scripts/modes_study.py: the gait-mode model's verdicts
        verdicts = section(modes, "## Verdicts")
        while verdicts and not verdicts[-1]:
            verdicts.pop()
        blocks["modes"] = [*verdicts, ""]
    infer = infer_lines(root)
    if infer:  # scripts/infer_study.py: dcgait infer against the nearest library gait
        blocks["infer"] = infer
    runs = sorted((root / "adapt_job").glob("*/adapt.json"))
    if runs:  # dcgait adapt's committed runs
        blocks["adapt_job"] = adapt_job_lines(runs, root)
    shrunk = root / "paper_shrunk"
    if shrunk.is_dir():  # the same study with the shrunk model, beside the paper's
        blocks["shrunk"] = summary_table(studies(shrunk)) + [""]
    for s in found:
        folder = Path(s.source).parent.relative_to(root).as_posix()
        blocks.setdefault(f"effects:{folder}", []).extend(effects_section(
            f"{s.name}: effects, CIs and minimum detectable effects", s.comparisons, NAMES))
    return blocks


def infer_lines(root: Path) -> list[str]:
    """``dcgait infer`` against the nearest library gait (``infer/**/report.md`` of
    ``scripts/infer_study.py``): one line per run found."""
    runs = [(label, root / "infer" / sub / "report.md") for label, sub in (
        ("the gait-mode model's beams (the default)", ""),
        ("the paper's factor graph's beams", "paper_model"),
        ("the default, on the validation heights 0.01, 0.03, 0.04 m", "validation/median"),
        ("a challenger replacing the nearest gait only by a paired test "
         "(`search.challenge=paired`), on the validation heights", "validation/paired"))]
    found = [(label, path, [line for line in path.read_text().splitlines()
                            if line.startswith("**Across")])
             for label, path in runs if path.is_file()]
    lines = [f"- With {label}{_one_run(path)}: {across[0].split(':', 1)[1].strip()}"
             for label, path, across in found if across]
    return lines + [""] if lines else []


def _one_run(report: Path) -> str:
    """`` (one job run per cell)`` where the study beside ``report`` ran one (its across
    line then does not say), else nothing."""
    record = report.parent / "provenance.json"
    runs = json.loads(record.read_text())["config"].get("runs", 1) if record.is_file() else 1
    return " (one job run per cell)" if runs == 1 else ""


def adapt_job_lines(runs: list[Path], root: Path) -> list[str]:
    """``dcgait adapt``'s committed runs (``adapt.json`` each): the design, the trials it used,
    its first trial and the chosen gait on the job's fresh rollouts, as a fraction of a study's
    reference for the robot where there is one (:func:`job_reference`)."""
    lines = ["| run | robot, faults | design (prior) | trials × rollouts used (stop) | first "
             "trial: reward, forward | chosen | fresh median reward, forward | / reference |",
             "|---|---|---|---|---|---|---|---|"]
    for path in runs:
        doc = json.loads(path.read_text())
        trials, judged = doc["beams"], doc["judged"]
        first = next(t for t in trials if t["trial"] == 1)
        chosen = trials[doc["chosen"]]
        faults = ", ".join(f"{f['leg']}:missing" if f.get("missing") else str(f)
                           for f in doc["robot"].get("faults", [])) or "none"
        reference, what = job_reference(doc, root)
        fraction = f"{judged['median_reward'] / reference:.2f} ({what})" if reference else "—"
        rollouts = sum(len(t["rewards"]) for t in trials)
        lines.append(
            f"| `{path.parent.name}` | {doc['robot']['name']}, {faults} | "
            f"{doc.get('design', '—')} ({doc['prior'].split(':')[0]}) | {len(trials)} × "
            f"{len(first['rewards'])} = {rollouts} ({doc['stop_reason']}) | "
            f"{first['median_reward']:.3f}, {statistics.median(first['y_dist']):.2f} m | "
            f"trial {chosen['trial']} ({chosen['label']}) | {judged['median_reward']:.3f}, "
            f"{judged['median_forward']:.2f} m ({len(judged['rewards'])} rollouts) | "
            f"{fraction} |")
    return lines + [""]


def job_reference(doc: dict, root: Path) -> tuple[float | None, str]:
    """The reference a job run's gait is a fraction of: for a damaged preset, the damage
    study's intact reference (``adapt/``); for an unseen robot of the unseen-robot study
    (``adapt_transfer/``, the same link lengths and obstacle height), its GA from scratch."""
    robot = Morphology(**doc["robot"])
    damage = root / "adapt" / "checkpoint.json"
    if robot.faults and robot.name in PRESETS and damage.is_file() and \
            robot.intact.identity() == PRESETS[robot.name].identity():
        ref = json.loads(damage.read_text())["references"].get(robot.name)
        if ref:
            return ref["fresh_median"], "intact reference"
    transfer = root / "adapt_transfer" / "checkpoint.json"
    if not robot.faults and transfer.is_file():
        state = json.loads(transfer.read_text())
        height = doc["terrain"]["obstacle_height"]
        for drawn in drawn_robots(TransferStudyConfig.from_dict(state["config"])):
            ref = state["references"].get(f"{drawn.name}_h{height:.3f}")
            if drawn.identity() == robot.identity() and ref:
                return ref["fresh_median"], f"GA from scratch on {drawn.name}"
    return None, ""


def map_lines(reports: list[dict]) -> list[str]:
    """The repertoires side by side, one column per robot, from ``report_<robot>.json``
    (``scripts/repertoire_report.py``): the build's record and the judged gaits."""
    def row(label, cell):
        return f"| {label} | " + " | ".join(cell(r["build"], r["judged"]) for r in reports) + " |"

    def paired(e):
        return f"{e['mean']:+.3f} [{e['low']:+.3f}, {e['high']:+.3f}], MDE {e['mde']:.3f}, " \
               f"p {e['p']:.2g}"

    return ["| | " + " | ".join(r["build"]["morphology"] for r in reports) + " |",
            "|---|" + "---|" * len(reports),
            row("rollouts (of the budget)", lambda b, j: f"{b['rollouts_spent']:,} "
                f"({b['budget']:,}, {'finished' if b['finished'] else 'resumable'})"),
            row("iterations, wall time", lambda b, j: f"{b['iterations']}, "
                f"{b['wall_s'] / 60:.1f} min"),
            row("elites / cells (coverage)", lambda b, j: f"{b['elites']:,} / {b['cells']:,} "
                f"({b['coverage']:.3f})"),
            row("QD-score (offset −1)", lambda b, j: f"{b['qd_score']:.1f}"),
            row("best / mean elite reward (build, medians of 3)",
                lambda b, j: f"{b['best_reward']:.3f} / {b['mean_reward']:.3f}"),
            row("chosen elite, fresh 12-rollout median",
                lambda b, j: f"{j['best_elite']['fresh_median']:.3f} (elite "
                f"{j['best_elite']['index']})"),
            row("library's best flat gait, same seeds",
                lambda b, j: f"{j['library_gait']['fresh_median']:.3f} "
                f"(`{j['library_gait']['id']}`)"),
            row("elite − library, paired", lambda b, j: paired(j["elite_minus_library"])),
            row(f"walkers ≥ 0.2 m among the top {reports[0]['judged']['walkers']['candidates']}",
                lambda b, j: str(j["walkers"]["count"])), "",
            *(f"- {r['build']['morphology']} robot: the map's chosen elite "
              f"{_verdict(r['judged']['elite_minus_library'])} the library's best flat-ground "
              f"gait on the same 12 fresh seeds." for r in reports), ""]


def _verdict(e: dict) -> str:
    """:meth:`dcgait.studies.stats.Effect.verdict` of an effect's record, in walking words."""
    words = {"beats": "walks farther than", "loses to": "walks less far than"}
    verdict = Effect(**e).verdict()
    return words.get(verdict, f"shows no detectable difference (MDE {e['mde']:.2f}) from")


def damage_lines(reports: list[dict], goal: float = 0.8) -> list[str]:
    """Per robot and kind of condition: the median recovered fraction of the best repertoire
    gait for the damaged robot and of the pre-damage gait, and how many conditions reach
    ``goal`` (``report_<robot>.json``'s ``damage`` records, :mod:`.damage_ceiling`)."""
    lines = ["| robot | conditions | best repertoire gait, median recovered | pre-damage gait "
             f"| at least {goal} | range |", "|---|---|---|---|---|---|"]
    for report in reports:
        robot, records = report["build"]["morphology"], report["damage"]["conditions"]
        for kind in dict.fromkeys(r["kind"] for r in records):
            fr = [r["recovered"] for r in records if r["kind"] == kind]
            pre = [r["pre_damage_recovered"] for r in records if r["kind"] == kind]
            lines.append(f"| {robot} | {kind} ({len(fr)}) | **{statistics.median(fr):.2f}** | "
                         f"{statistics.median(pre):.2f} | {sum(f >= goal for f in fr)} of "
                         f"{len(fr)} | {min(fr):.2f}–{max(fr):.2f} |")
    return lines + [""]


#: The repository's documents (relative to its root) whose marked blocks quote ``results/``.
DOCUMENTS = ("README.md", "docs/results.md", "docs/repertoire.md", "docs/adapt.md")


MARKER = re.compile(r"(<!-- claims:(?P<name>[\w:]+) -->\n)(?P<body>.*?)"
                    r"(<!-- /claims:(?P=name) -->)", re.S)


def fill(text: str, blocks: dict[str, list[str]]) -> str:
    """``text`` with every marked block replaced by its generated lines."""
    def replace(m):
        name = m.group("name")
        if name not in blocks:
            raise KeyError(f"no generated block named {name!r}")
        return m.group(1) + "\n".join(blocks[name]) + "\n" + m.group(4)
    return MARKER.sub(replace, text)


def marked(text: str) -> dict[str, str]:
    """The marked blocks of ``text`` by name, as they stand."""
    return {m.group("name"): m.group("body") for m in MARKER.finditer(text)}



def refresh(root: Path, documents: tuple[Path, ...] = ()) -> dict[str, list[str]]:
    """Rewrite, atomically, the marked blocks of every ``report.md`` under ``root`` and of
    ``documents`` with :func:`claims` of ``root``; a report's ``effects`` block is its own
    folder's. Returns the blocks."""
    from .._io import atomic_write_text

    root = Path(root)
    blocks = claims(root)
    for path in (*documents, *sorted(root.glob("**/report.md"))):
        text = path.read_text()
        if not marked(text):
            continue
        folder = path.parent.relative_to(root).as_posix() if path.is_relative_to(root) else ""
        mine = {**blocks, "effects": blocks.get(f"effects:{folder}", [])}
        atomic_write_text(path, fill(text, mine))
    return blocks
