"""The ``dcgait`` command: one entry point for the jobs, each still a Hydra app."""

from __future__ import annotations

import importlib.metadata
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import random_robots, synthetic_library

from dcgait.cli import CONF, JOBS, PACKAGE

ROOT = Path(__file__).resolve().parent.parent


def dcgait(*args, cwd=None, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "dcgait", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=timeout)


def test_every_job_has_its_module_and_config_in_the_package():
    assert all((PACKAGE / "jobs" / f"{module}.py").is_file() and (CONF / f"{config}.yaml")
               .is_file() for module, config, _ in JOBS.values())
    scripts = importlib.metadata.entry_points(group="console_scripts")
    assert scripts["dcgait"].value == "dcgait.cli:main"


def test_usage_lists_the_jobs_and_bad_jobs_fail_in_one_line(tmp_path):
    bare = dcgait(cwd=tmp_path)
    assert bare.returncode == 2 and all(f"  {job} " in bare.stdout for job in JOBS)
    assert dcgait("--help", cwd=tmp_path).returncode == 0
    bad = dcgait("fly", cwd=tmp_path)
    assert bad.returncode == 2
    assert bad.stderr == ("error: dcgait fly: no such job; choose one of "
                          + ", ".join(JOBS) + "\n")


@pytest.mark.parametrize("job", list(JOBS))
def test_every_jobs_help(job, tmp_path):
    out = dcgait(job, "--help", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.startswith(f"dcgait {job}: ")
    head, settings = out.stdout.split("Settings (defaults), with their comments:")
    assert f"dcgait {job}" in head.split("\n", 1)[1]
    # how long the default run takes, and each setting with its config comment
    assert any(word in head.split("\n")[0] for word in ("second", "minute", "hour", "min"))
    assert f"# --- {JOBS[job][1]}.yaml" in settings and "\n# " in settings


def test_job_help_says_what_it_does_with_examples_and_settings(tmp_path):
    out = dcgait("infer", "--help", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("dcgait infer: gaits for a robot and terrain")
    assert "dcgait infer robot=tall" in out.stdout and "python scripts/" not in out.stdout
    assert "# --- terrain/flat.yaml" in out.stdout and "obstacle_height: 0.0" in out.stdout
    assert not list(tmp_path.iterdir())  # help writes no run folder


def test_a_job_runs_through_the_command_with_hydra_overrides(tmp_path):
    library = tmp_path / "library.json"
    synthetic_library(3, seed=0, robots=tuple(random_robots(3))).save(library)
    out = dcgait("train", "features=small", "train.epochs=2", f"library.path={library}",
                 f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "run" / "model.pt").is_file()
    assert (tmp_path / "run" / ".hydra" / "config.yaml").is_file()
    bad = dcgait("train", f"library.path={tmp_path / 'none.json'}",
                 f"hydra.run.dir={tmp_path / 'bad'}", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.startswith("error: library")


@pytest.mark.parametrize("override,message", [
    ("terain.obstacle_height=0.03", "error: dcgait infer: terain.obstacle_height=0.03: no "
     "setting 'terain.obstacle_height'; did you mean terrain.obstacle_height?"),
    ("robot=tal", "error: dcgait infer: In 'infer': Could not find 'robot/tal' (options: "
     "asymmetric, normal, normal_long_middle, tall, tall_short_middle)"),
])
def test_a_mistyped_setting_is_one_line_naming_the_nearest(override, message, tmp_path):
    out = dcgait("infer", override, f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert out.returncode == 2 and out.stderr == message + "\n" and out.stdout == ""
    assert not list(tmp_path.iterdir())  # nothing ran, no run folder


def test_no_job_key_is_shadowed_by_a_config_group():
    """``key=value`` on the command line names a config group when ``dcgait/conf/<key>/``
    exists: a job's plain key of that name could never be set."""
    import yaml

    from dcgait.cli import CONF, JOBS

    groups = {p.name for p in CONF.iterdir() if p.is_dir()}
    for job, (_, config, _) in JOBS.items():
        doc = yaml.safe_load((CONF / f"{config}.yaml").read_text())
        chosen = {next(iter(d)).split(" ")[-1] for d in doc.get("defaults", [])
                  if isinstance(d, dict)}
        shadowed = sorted((set(doc) - {"defaults"} - chosen) & groups)
        assert not shadowed, f"dcgait {job}: key(s) {shadowed} shadowed by config groups"
