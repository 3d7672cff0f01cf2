"""The jobs end to end, as a user runs them: Hydra scripts in subprocesses."""

from __future__ import annotations

import csv
import json
import statistics
import subprocess
import sys

import pytest
import yaml
from conftest import FAST, REPO, run

from dcgait.factor_graph import FactorGraph, save_checkpoint
from dcgait.features import Discretization, FeatureSpec
from dcgait.robot import PRESETS
from dcgait.training import LabelledSet, train


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A small-spec model on a synthetic library that contains the normal robot's heights."""
    from conftest import synthetic_library

    out = tmp_path_factory.mktemp("model")
    library = synthetic_library(24, seed=3, robots=(PRESETS["normal"], PRESETS["tall"]))
    for height in (0.0, 0.05):  # the flat-ground and 0.05 m gaits the experiment looks up
        ex = library.select("normal")[0]
        library.add(type(ex)(f"normal_h{height:.3f}_fixed", "walk", {"obstacle_height": height},
                             ex.morphology, ex.params, 0.1, {"population": 4, "generations": 1,
                                                             "offspring": 2, "tournament": 2,
                                                             "rollouts": 1}, 0))
    library.save(out / "library.json")
    small = REPO / "dcgait/conf/features/small.yaml"
    spec = FeatureSpec.from_dict(yaml.safe_load(small.read_text()))
    discretization = Discretization(spec.levels)
    model, _ = train(FactorGraph(spec), LabelledSet.from_library(library, spec, discretization),
                     {"epochs": 30}, seed=0)
    save_checkpoint(out / "model.pt", model, {"source": "tests"})
    return out


def test_infer_search_paper_verifies_the_papers_beams(trained, tmp_path):
    out = run("infer.py", f"checkpoint={trained / 'model.pt'}", "search=paper",
              "search.rollouts=3", "render=true", f"hydra.run.dir={tmp_path}", *FAST)
    assert out.returncode == 0, out.stderr
    doc = json.loads((tmp_path / "beams.json").read_text())
    beams = doc["beams"]
    assert len(beams) == 8 and all(len(b["rewards"]) == 3 and len(b["params"]) == 48
                                   for b in beams)
    medians = [b["median_reward"] for b in beams]
    assert doc["chosen"] == medians.index(max(medians))
    assert [b["log_likelihood"] for b in beams] == sorted(
        (b["log_likelihood"] for b in beams), reverse=True)
    assert doc["provenance"]["git_revision"] and "library" not in doc["provenance"]
    assert doc["plan"] == "8 model beams x 3 rollouts: 24 rollouts"
    assert f"rollout plan: {doc['plan']}" in out.stdout
    headline = [line for line in out.stdout.splitlines() if line.startswith("chosen: ")]
    assert len(headline) == 1 and headline[0].startswith(f"chosen: model beam {doc['chosen']} ")
    assert " m (medians over its 3 rollouts)" in headline[0]
    # the terminal's lines are in the run's log file too, timestamped
    assert headline[0] in (tmp_path / "infer.log").read_text()
    assert (tmp_path / "gait.gif").read_bytes()[:6] == b"GIF89a"
    assert [(b["source"], b["label"], b["provenance"]) for b in beams] == [
        ("beam", f"model beam {i}", {"beam": i}) for i in range(8)]


def test_infer_proposes_beams_and_library_gaits_by_default(trained, tmp_path):
    out = run("infer.py", f"checkpoint={trained / 'model.pt'}", "search.screen_rollouts=1",
              "search.keep=2", "search.rollouts=2", f"hydra.run.dir={tmp_path}",
              *FAST)
    assert out.returncode == 0, out.stderr
    doc = json.loads((tmp_path / "beams.json").read_text())
    candidates = doc["beams"]
    assert [c["source"] for c in candidates] == ["beam"] * 8 + ["library"] * 8
    library = [c for c in candidates if c["source"] == "library"]
    # retrieval's order, nearest first: the shipped library's flat-ground normal gaits lead
    assert [c["provenance"]["retrieval_rank"] for c in library] == list(range(8))
    assert {c["provenance"]["id"] for c in library[:2]} == {"normal_h0.000_s0",
                                                           "normal_h0.000_s1"}
    assert all(c["label"] == f"library gait {c['provenance']['id']}"
               and c["log_likelihood"] is None and c["levels"] is None for c in library)
    assert doc["plan"] == ("16 proposals (8 model beams, 8 library gaits) x 1 rollouts, the "
                           "nearest library gait and the best other x 2 more, chosen on those: "
                           "20 rollouts")
    # the nearest library gait (#8) is a finalist whatever its screening
    assert sorted(len(c["seeds"]) for c in candidates) == [1] * 14 + [3] * 2
    assert len(candidates[8]["seeds"]) == 3 and len(candidates[doc["chosen"]]["seeds"]) == 3
    assert doc["provenance"]["library_sha256"] and doc["provenance"]["model"]
    assert "faults: none" in out.stdout and "forward y (m)" in out.stdout
    render = subprocess.run([sys.executable, "-m", "dcgait.jobs.render",
                             f"source={tmp_path / 'beams.json'}", "gif=false",
                             f"hydra.run.dir={tmp_path / 'render'}", *FAST[1:]], cwd=tmp_path,
                            capture_output=True, text=True, timeout=600)
    assert render.returncode == 0, render.stderr[-2000:]
    assert (tmp_path / "render" / "filmstrip.png").is_file()


def test_the_gait_mode_model_trains_exports_and_infers(trained, tmp_path):
    library = trained / "library.json"
    out = run("train.py", "model=modes", "features=small", "model.epochs=50",
              f"library.path={library}", f"hydra.run.dir={tmp_path / 'train'}")
    assert out.returncode == 0, out.stderr[-2000:]
    modes = tmp_path / "train" / "modes.pt"
    assert "gait modes" in out.stdout and (tmp_path / "train" / "tensorboard").is_dir()
    out = run("export.py", f"checkpoint={modes}", "features=small",
              f"out_dir={tmp_path / 'export'}", f"hydra.run.dir={tmp_path / 'export'}")
    assert out.returncode == 0, out.stderr[-2000:]
    assert {p.name for p in (tmp_path / "export").glob("*.pt*")} == {"robot_inference.pt",
                                                                     "cpg.pt"}
    out = run("infer.py", f"checkpoint={modes}", f"library.path={library}",
              "search.screen_rollouts=1", "search.keep=2", "search.rollouts=1",
              f"hydra.run.dir={tmp_path / 'infer'}", *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    doc = json.loads((tmp_path / "infer" / "beams.json").read_text())
    beams = [b for b in doc["beams"] if b["source"] == "beam"]
    near = [b["params"] for b in doc["beams"] if b["source"] == "library"]
    assert len(beams) == 8 and not any(b["params"] in near for b in beams)
    assert all(b["label"].startswith(f"model beam {b['provenance']['beam']} (")
               and b["provenance"]["mode"] in b["label"] for b in beams)


@pytest.mark.parametrize("model,shipped", [([], "model.pt"), (["model=modes"], "modes.pt")])
def test_search_paper_is_the_papers_factor_graph_unless_a_model_is_named(model, shipped,
                                                                         tmp_path):
    out = run("infer.py", "search=paper", "search.rollouts=1", *model,
              f"hydra.run.dir={tmp_path}", *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    doc = json.loads((tmp_path / "beams.json").read_text())
    assert doc["provenance"]["model"].endswith(f"dcgait/data/{shipped}")


def test_the_modes_study_judges_first_answers_and_reports_from_its_rollouts(trained, tmp_path):
    from conftest import synthetic_library

    synthetic_library(10, seed=4, robots=(PRESETS["normal"], PRESETS["tall"])).save(
        tmp_path / "library.json")
    out = run("modes_study.py", f"checkpoint={trained / 'model.pt'}",
              f"library.path={tmp_path / 'library.json'}", "train.epochs=5", "fresh_rollouts=2",
              "~designs", "+designs={a: {}, b: {l2: 1.0}}",
              "bootstrap_resamples=50", f"out={tmp_path / 'modes'}",
              f"hydra.run.dir={tmp_path / 'run'}", *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    summary = json.loads((tmp_path / "modes" / "summary.json").read_text())
    assert summary["chosen_design"] == max(summary["validation_scores"],
                                           key=summary["validation_scores"].get)
    with (tmp_path / "modes" / "rollouts.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert {r["study"] for r in rows} == {"context", "in_sample", "robot"}
    assert {int(r["seed"]) for r in rows} == {1400200, 1400201}
    report = (tmp_path / "modes" / "report.md").read_text()
    assert "## Verdicts" in report and "## Can the model fit its data?" in report
    again = run("modes_study.py", "report_only=true", f"out={tmp_path / 'modes'}",
                "bootstrap_resamples=50", f"hydra.run.dir={tmp_path / 'again'}")
    assert again.returncode == 0, again.stderr[-2000:]
    assert (tmp_path / "modes" / "report.md").read_text() == report


def test_infer_screens_beams_and_draws_with_search_adapt(trained, tmp_path):
    out = run("infer.py", f"checkpoint={trained / 'model.pt'}", "search=adapt",
              "search.proposals=10", "search.screen_rollouts=1", "search.keep=2",
              "search.rollouts=2", f"hydra.run.dir={tmp_path}", *FAST)
    assert out.returncode == 0, out.stderr
    doc = json.loads((tmp_path / "beams.json").read_text())
    candidates = doc["beams"]
    assert [c["source"] for c in candidates] == ["beam"] * 8 + ["draw"] * 2
    # screened on the seed plan's screening seed, the 2 best confirmed on 1000000-1
    assert sorted(len(c["seeds"]) for c in candidates) == [1] * 8 + [3] * 2
    finalists = [c for c in candidates if len(c["seeds"]) == 3]
    assert all(c["seeds"] == [1000100, 1000000, 1000001] for c in finalists)
    assert doc["chosen"] in [c["rank"] for c in finalists]
    assert candidates[doc["chosen"]]["median_reward"] == max(c["median_reward"]
                                                            for c in finalists)
    # scored in the same table as the beams: no draw is more likely than the top beam
    assert all(c["log_likelihood"] <= candidates[0]["log_likelihood"] for c in candidates)
    bad = run("infer.py", f"checkpoint={trained / 'model.pt'}", "search.proposals=4",
              f"hydra.run.dir={tmp_path}/bad", *FAST)
    assert bad.returncode != 0 and "Traceback" not in bad.stderr
    assert "search.proposals=4 is less than search.width=8" in bad.stderr
    for override, message in (("search.screen_rollouts=0", "search.screen_rollouts=0: need an "
                                                           "integer >= 1"),
                              ("search.keep=17", "search.keep=17 is more than "
                                                 "search.proposals=16")):
        bad = run("infer.py", f"checkpoint={trained / 'model.pt'}", "search=adapt", override,
                  f"hydra.run.dir={tmp_path}/bad", *FAST)
        assert bad.returncode != 0 and "Traceback" not in bad.stderr
        assert message in bad.stderr


@pytest.mark.parametrize("override,message", [
    ("robot=huge", "Could not find 'robot/huge'"),
    ("terrain.obstacle_height=-0.1", "error: terrain.obstacle_height=-0.1"),
    ("robot.coxa=[0.05,0.05,0.05,0.05,0.05,9]", "error: robot.coxa of leg RB"),
    ("checkpoint=/nonexistent/model.pt", "error: checkpoint /nonexistent/model.pt: no such file"),
    ("search.retrieved=-1", "error: search.retrieved=-1: need an integer >= 0"),
    ("library.path=/nonexistent/library.json", "/nonexistent/library.json"),
])
def test_infer_rejects_bad_input_with_one_line(trained, tmp_path, override, message):
    args = [f"checkpoint={trained / 'model.pt'}", f"hydra.run.dir={tmp_path}/run", *FAST]
    out = run("infer.py", *args, override)
    assert out.returncode != 0
    assert message in out.stderr and "Traceback" not in out.stderr
    if out.returncode == 2:  # rejected by dcgait (not by Hydra's config loader)
        assert not (tmp_path / "run").exists()  # a rejected run leaves no output folder


def test_reproduce_quick_writes_every_artifact(trained, tmp_path):
    out = run("reproduce.py", "stages=[paper]", "experiment=quick",
              f"library.path={trained / 'library.json'}",
              f"checkpoint={trained / 'model.pt'}", f"cache={tmp_path / 'cache.json'}",
              "train.epochs=5", "experiment.fresh_rollouts=3", f"hydra.run.dir={tmp_path}",
              *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    with (tmp_path / "rollouts.csv").open() as f:
        rows = list(csv.DictReader(f))
    protocol = [r for r in rows if r["phase"] == "protocol"]
    fresh = [r for r in rows if r["phase"] == "fresh"]
    # 2 heights x (1 + 1 + 2 + 2 candidates) x 2 rollouts; per screened method 2 heights x
    # (3 proposals x 1 rollout + the 2 best x 2); the baselines 2 heights x (2 + 2 + 1) x 2
    assert len(protocol) == 24 + 2 * 2 * 7 + 20
    methods = {"ga", "ga_flat", "random", "graphical_model", "graphical_model_screened",
               "random_screened", "retrieval", "context_free", "ga_snapped"}
    assert {r["method"] for r in rows} == methods
    # every method's kept gait again on 3 fresh seeds no choice saw
    for method in methods:
        for height in ("0.0", "0.05"):
            again = [r for r in fresh if r["method"] == method and r["height"] == height]
            assert sorted(int(r["seed"]) for r in again) == [1000200, 1000201, 1000202]
            kept = {r["candidate"] for r in protocol if r["method"] == method
                    and r["height"] == height and r["chosen"] == "True"}
            assert {r["candidate"] for r in again} == kept and len(kept) == 1
    kept = [r for r in protocol if r["method"] == "graphical_model_screened"
            and r["chosen"] == "True" and r["height"] == "0.0"]
    assert sorted(int(r["seed"]) for r in kept) == [1000000, 1000001, 1000100]
    with (tmp_path / "efficiency_fresh.csv").open() as f:
        incumbents = list(csv.DictReader(f))  # budget 4: the incumbent after 4 candidates
    assert {r["method"] for r in incumbents} == {"graphical_model", "context_free", "random",
                                                 "cma_es", "ga_scratch", "retrieval"}
    assert all(r["candidates"] == "4" for r in incumbents)
    for name in ("fig5_normal.png", "efficiency.png", "filmstrip.png", "limit_cycles.png",
                 "anova_normal.txt", "anova_gm_random_normal.txt", "paired_tests.csv",
                 "report.md", "provenance.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    with (tmp_path / "paired_tests.csv").open() as f:
        tests = list(csv.DictReader(f))
    rivals = {(t["method"], t["baseline"]) for t in tests}
    assert {("graphical_model", b) for b in ("random", "retrieval", "context_free",
                                             "ga_snapped", "ga")} <= rivals
    assert all(0.0 <= float(t["p"]) <= float(t["holm_p"]) <= 1.0 for t in tests)
    # one context left out: the model retrained without it, against the rest's answers
    with (tmp_path / "held_out_rollouts.csv").open() as f:
        held = list(csv.DictReader(f))
    assert {r["method"] for r in held} == {
        "ga", "random", "graphical_model", "retrieval", "context_free", "graphical_model_modes",
        "graphical_model_gaits", "graphical_model_refined", "graphical_model_first",
        "graphical_model_modes_first", "graphical_model_gaits_first",
        "graphical_model_refined_first", "retrieval_first", "context_free_first"}
    first = [r for r in held if r["method"].endswith("_first")]
    assert {r["phase"] for r in first} == {"fresh"} and {r["candidate"] for r in first} == {"0"}
    assert {r["split"] for r in held} <= {"validation", "test"}
    assert all(r["spread"] == "" for r in first)
    assert all(0.0 <= float(r["spread"]) <= 48.0 for r in held if r["method"] == "retrieval")
    assert len({(r["robot"], r["height"]) for r in held}) == 1
    assert (tmp_path / "held_out_tests.csv").stat().st_size > 0
    report = (tmp_path / "report.md").read_text()
    assert "fig6_tall.png" not in report  # the quick run has one robot
    assert "With 3 paired rollouts the smallest two-sided Wilcoxon p is 0.2500" in report
    assert report.count("Chosen: **") == 2
    # the ANOVAs are over the paper's four methods and over the model and random alone
    assert "screened" not in (tmp_path / "anova_normal.txt").read_text()
    assert "retrieval" not in (tmp_path / "anova_gm_random_normal.txt").read_text()
    # every study's effects with their CIs and MDEs, generated from the run's rollouts
    assert "## Figs. 5-6, normal robot: effects, CIs and minimum detectable effects" in report
    assert "**the model (its beams) vs retrieval**: across 2 cells " in report
    tables = run("results_tables.py", str(tmp_path))
    assert tables.returncode == 0, tables.stderr[-2000:]
    assert "| normal: height (m) | GA |" in tables.stdout
    assert "| Figs. 5-6, normal robot (2) | the model (its beams) | " in tables.stdout
    assert "| contexts held out, test (" in tables.stdout or \
        "contexts held out" not in tables.stdout


def test_library_multirun_jobs_share_one_file(tmp_path):
    """Two parallel Hydra jobs (joblib) add their entries to the same library, under a lock."""
    lib = tmp_path / "lib.json"
    out = run("build_library.py", "-m", "hydra/launcher=joblib", f"hydra.sweep.dir={tmp_path}/s",
              "ga=tiny", f"library.path={lib}", f"library.checkpoint_dir={tmp_path}/ck",
              "library.only_robot=normal,tall", "library.only_height=0.0", *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    from dcgait.library import BehaviorLibrary

    assert sorted(BehaviorLibrary.load(lib).ids()) == [
        "normal_h0.000_s0", "normal_h0.000_s1", "tall_h0.000_s0"]
    rerun = run("build_library.py", "ga=tiny", f"library.path={lib}",
                f"library.checkpoint_dir={tmp_path}/ck", "library.only_robot=normal",
                "library.only_height=0.0", f"hydra.run.dir={tmp_path}/r", *FAST)
    assert "2 of 2 entries done" in rerun.stdout
    # under other CPG constants the same 48 numbers are other gaits: no silent mixing
    before = lib.read_bytes()
    other = run("build_library.py", "ga=tiny", f"library.path={lib}", "cpg.lam=3.0",
                f"library.checkpoint_dir={tmp_path}/ck", f"hydra.run.dir={tmp_path}/o", *FAST)
    assert other.returncode != 0 and "Traceback" not in other.stderr
    assert "holds gaits learned with other cpg settings (cpg.lam: 4.0 there, 3.0 now)" \
        in other.stderr and lib.read_bytes() == before


def test_library_report_checks_gaits_coupling_and_labels(trained, tmp_path):
    from dcgait.library import BehaviorLibrary

    library = BehaviorLibrary.load(trained / "library.json")
    small = BehaviorLibrary([library.select("normal", 0.0)[0], library.select("normal",
                                                                              0.05)[0]])
    small.save(tmp_path / "lib.json")
    out = run("library_report.py", f"library.path={tmp_path / 'lib.json'}",
              "random_candidates=4", "rollouts=2", "coupling_draws=2",
              f"hydra.run.dir={tmp_path}/r", *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    report = (tmp_path / "r" / "library_report.md").read_text()
    rows = [line for line in report.splitlines() if line.startswith("| normal_")]
    assert len(rows) == 2 and all(len(r.split("|")) == 11 for r in rows)
    assert "the re-selection median (which chose the gait) minus fresh median" in report
    assert "stored reward minus fresh median: " in report
    assert "Across entries (Wilcoxon signed-rank" in report and "paired by seed p = " in report
    assert "Replacing the coupling lowers the fresh median" in report
    assert "The tripod gait" in report and "Fig. 5 claim" in report


def test_coordination_figure_and_table(tmp_path):
    out = run("coordination.py", "seeds=8", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr[-2000:]
    assert (tmp_path / "coordination.png").stat().st_size > 0
    table = (tmp_path / "coordination.md").read_text().splitlines()
    assert [line.split(" | ")[0] for line in table[2:]] == [
        "| tripod K", "| side K", "| K = 0 (tripod pattern)"]
    assert table[-1].endswith("| 0% | 0% | 0% |")


def test_render_writes_a_gif_of_the_rollout_from_anywhere(trained, tmp_path):
    """From another folder, a library entry's rollout as an animated GIF (real PyBullet,
    TinyRenderer), with the filmstrip and limit cycles."""
    from PIL import Image

    from dcgait.library import BehaviorLibrary

    entry = BehaviorLibrary.load(trained / "library.json").ids()[0]
    out = subprocess.run([sys.executable, "-m", "dcgait.jobs.render", f"source={entry}",
                          f"library.path={trained / 'library.json'}", "fps=20",
                          f"hydra.run.dir={tmp_path / 'run'}", *FAST[1:]], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    gif = Image.open(tmp_path / "run" / "gait.gif")
    assert gif.n_frames == 0.5 * 20 + 1 and gif.size == (384, 256)
    assert Image.open(tmp_path / "run" / "filmstrip.png").size[1] >= 240
    bad = subprocess.run([sys.executable, "-m", "dcgait.jobs.render", "source=nope",
                          f"library.path={trained / 'library.json'}",
                          f"hydra.run.dir={tmp_path / 'bad'}"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.startswith("error:")


def test_ctrl_c_stops_a_library_build_cleanly_and_it_resumes_to_the_same_result(tmp_path):
    """SIGINT in the middle of a pool-evaluated build: one line, exit 130, no worker
    tracebacks or leaked semaphores; the same command then finishes with the library an
    uninterrupted build writes."""
    import signal
    import time

    from dcgait.library import BehaviorLibrary

    def build(name, **kw):
        # The build gets SIGINT's default disposition, as from a terminal: a test run started
        # in the background (`cmd &`) inherits SIGINT ignored, and so would every child.
        kw.setdefault("preexec_fn", lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        return subprocess.Popen(
            [sys.executable, "-m", "dcgait.jobs.build_library", "ga=tiny", "ga.generations=8",
             "evaluator=pool", "evaluator.workers=2", f"library.path={tmp_path / name}.json",
             f"library.checkpoint_dir={tmp_path / name}", "library.only_robot=normal",
             "library.only_height=0.0", f"hydra.run.dir={tmp_path / name}_run", *FAST[1:]],
            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)

    job = build("interrupted")
    def checkpointed():  # the entry's GA checkpoint, named by the build's settings
        return list((tmp_path / "interrupted").glob("normal_h0.000_s0_*.pt"))

    deadline = time.time() + 300
    while not checkpointed() and time.time() < deadline and job.poll() is None:
        time.sleep(0.2)
    assert job.poll() is None, "the build ended before it could be interrupted"
    job.send_signal(signal.SIGINT)
    _, stderr = job.communicate(timeout=120)
    assert job.returncode == 130, stderr[-2000:]
    assert "interrupted: workers stopped" in stderr
    assert "Traceback" not in stderr and "leaked semaphore" not in stderr
    resumed = build("interrupted")
    assert resumed.wait(timeout=600) == 0, resumed.stderr.read()[-2000:]
    whole = build("whole")
    assert whole.wait(timeout=600) == 0, whole.stderr.read()[-2000:]
    a, b = (BehaviorLibrary.load(tmp_path / f"{n}.json") for n in ("interrupted", "whole"))
    assert a.ids() == b.ids() == ["normal_h0.000_s0", "normal_h0.000_s1"]
    assert all(a[i].params == b[i].params and a[i].reward == b[i].reward for i in a.ids())


def _tables(text: str) -> list[str]:
    """The markdown tables of ``text``, each as its lines joined."""
    tables, rows = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            rows.append(line)
        elif rows:
            tables.append("\n".join(rows))
            rows = []
    return tables


def test_the_results_medians_are_the_committed_runs():
    # docs/results.md's Figs. 5-6 medians are results_tables.py's output on the committed
    # results (the claims are checked by tests/test_claims.py); they must still be so.
    out = run("results_tables.py")
    assert out.returncode == 0, out.stderr[-2000:]
    medians = [t for t in _tables(out.stdout) if t.startswith(("| normal: height (m) |",
                                                               "| tall: height (m) |"))]
    results = _tables((REPO / "docs/results.md").read_text())
    # results/paper's two robots come first, then the heights the library lacks
    assert len(medians) == 4 and all(t in results for t in medians[:2])


def test_reproduce_library_ceiling(trained, tmp_path):
    # every library gait on the held-out context, and the same kept gaits as the held-out study
    out = run("reproduce.py", "stages=[paper,ceiling]", "experiment=quick",
              "experiment.screen={}", "experiment.generalization=true",
              f"library.path={trained / 'library.json'}",
              f"checkpoint={trained / 'model.pt'}", f"cache={tmp_path / 'cache.json'}",
              f"hydra.run.dir={tmp_path}", *FAST)
    assert out.returncode == 0, out.stderr[-2000:]
    study = tmp_path / "library_ceiling"
    with open(study / "ceiling_rollouts.csv") as f:
        rows = list(csv.DictReader(f))
    gaits = {r["candidate"] for r in rows} - {"-1"}
    assert len(gaits) == 24  # the 26 examples but the held-out context's two
    assert len(rows) == len(gaits) * (2 + 2) + 2  # protocol and fresh each, the GA fresh
    from dcgait.studies.ceiling import ceiling_choices

    for r in rows:
        r.update({k: int(r[k]) for k in ("candidate", "seed", "retrieval",
                                         "graphical_model_gaits")},
                 reward=float(r["reward"]), height=float(r["height"]))
    kept = ceiling_choices(rows)
    with open(tmp_path / "held_out_rollouts.csv") as f:
        held = [r for r in csv.DictReader(f) if r["phase"] == "fresh" and r["chosen"] == "True"]
    for method in ("retrieval", "graphical_model_gaits", "ga"):
        mine = sorted((r["seed"], r["reward"]) for r in kept if r["method"] == method)
        theirs = sorted((int(r["seed"]), float(r["reward"])) for r in held
                        if r["method"] == method)
        assert mine == theirs and len(mine) == 2, method
    best = max(statistics.median(r["reward"] for r in kept if r["method"] == m)
               for m in ("retrieval", "graphical_model_gaits", "every_gait"))
    assert statistics.median(
        r["reward"] for r in kept if r["method"] == "best_gait_fresh") >= best
    report = (study / "report.md").read_text()
    assert "| normal 0.040 m | test |" in report
    assert "the library's best gait is among retrieval's candidates in " in report
    assert "`library_ceiling/report.md`" in (tmp_path / "report.md").read_text()
    # the cross-evaluation: every library gait in every library context, on seeds of its own
    with open(study / "transfer_rollouts.csv") as f:
        cross = list(csv.DictReader(f))
    contexts = {(r["robot"], r["height"]) for r in cross}
    assert len(cross) == 26 * len(contexts) and len(contexts) > 1
    assert not {int(r["seed"]) for r in cross} & {r["seed"] for r in rows}
    assert "## Which library gait transfers" in report and "| 0.01 | 0.05 | 2 |" in report
    assert "- **transfer, " in (tmp_path / "report.md").read_text()
    with open(study / "transfer_tests.csv") as f:
        tests = list(csv.DictReader(f))
    cells = {(t["held_out"], t["robot"], t["height"]) for t in tests}
    assert {c for c in cells if c[0] != "robot"} == {("context", "normal", "0.04"),
                                                     ("height", "normal", "0.025")}
    assert {c[1] for c in cells if c[0] == "robot"} == {r for r, _ in contexts}
    assert {t["baseline"] for t in tests} == {"retrieval", "random", "context_free", "ga",
                                              "ga_snapped"}
    # each rival's rollouts are those of the study of its kind
    for kind, theirs, match in (("contexts", "held_out_rollouts.csv", ("normal", "0.04")),
                                ("robots", "generalization.csv", None)):
        with open(study / f"transfer_held_out_{kind}.csv") as f:
            mine = list(csv.DictReader(f))
        with open(tmp_path / theirs) as f:
            other = list(csv.DictReader(f))
        for method in ("retrieval", "random", "context_free", "ga"):
            pick = [sorted((r["robot"], r["height"], r["phase"], r["seed"], r["reward"])
                           for r in rs if r["method"] == method and r["chosen"] == "True"
                           and (match is None or (r["robot"], r["height"]) == match))
                    for rs in (mine, other)]
            assert pick[0] == pick[1] and pick[0], (kind, method)
    assert "### The headroom, cross-fitted" in report
    tables = run("results_tables.py", str(tmp_path))
    assert tables.returncode == 0, tables.stderr[-2000:]
    assert "| heights the library lacks, transfer ranker (1) | the transfer ranker | " \
           in tables.stdout


def test_the_damage_ga_runs_resumes_and_reports_beside_the_intact_reference(tmp_path):
    out = tmp_path / "ga"
    args = [*FAST, "ga=tiny", "'cells=[normal_LM_missing]'", "fresh_rollouts=2",
            f"out={out}", f"hydra.run.dir={tmp_path / 'run'}"]
    done = run("damage_ga.py", *[a.strip("'") for a in args])
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads((out / "report.json").read_text())["damage"]["conditions"]
    assert [r["condition"] for r in report] == ["normal_LM_missing"]
    assert len(report[0]["fresh_rewards"]) == 2 and report[0]["ga_seed"] == 6000
    assert report[0]["fresh_median"] == pytest.approx(
        statistics.median(report[0]["fresh_rewards"]))
    assert (out / "ga" / "normal_LM_missing.pt").is_file()
    text = (out / "report.md").read_text()
    assert "| normal_LM_missing |" in text  # the committed study's intact reference beside it
    again = run("damage_ga.py", *[a.strip("'") for a in args])  # done cells are kept
    assert again.returncode == 0 and "GA reward" not in again.stderr
    assert json.loads((out / "report.json").read_text())["damage"]["conditions"] == report
    (out / "report.md").unlink()
    assert run("damage_ga.py", "report_only=true", f"out={out}",
               f"hydra.run.dir={tmp_path / 'run2'}").returncode == 0
    assert (out / "report.md").read_text() == text
    bad = run("damage_ga.py", *FAST, "cells=[normal_LM_gone]", f"out={tmp_path / 'bad'}",
              f"hydra.run.dir={tmp_path / 'run3'}")
    assert bad.returncode != 0 and "Traceback" not in bad.stderr
    assert bad.stderr.strip().splitlines()[-1].endswith(
        "cells: no cell 'normal_LM_gone' in damage set field (names are "
        "<preset>_<condition>, e.g. normal_LM_missing)")
