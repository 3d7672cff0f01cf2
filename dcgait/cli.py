"""``dcgait <job> [overrides]``: one command for the jobs in ``scripts/``.

Each job is a Hydra app (its config in ``conf/``); this front end only finds the job's
script, names the command after the job and runs it with the rest of the command line, so
``dcgait infer robot=tall`` is ``python scripts/infer.py robot=tall``.
"""

from __future__ import annotations

import ast
import runpy
import sys
from pathlib import Path

#: job -> (script in scripts/, what it does)
JOBS = {
    "infer": ("infer.py", "gaits for a robot and terrain: the model's beams and the "
                          "library's nearest gaits judged by rollouts, the table (beams.json)"),
    "adapt": ("adapt.py", "a gait for a robot in a few trials: Bayesian optimization "
                          "from a prior of offline gaits (adapt.json, adapt.png)"),
    "train": ("train.py", "train the factor graph on a library (model.pt, TensorBoard)"),
    "export": ("export.py", "TorchScript and torch.export artifacts for the robot"),
    "build-library": ("build_library.py", "the GA runs of a behavior library (resumable)"),
    "reproduce": ("reproduce.py", "the paper's Figs. 5-6 with baselines, fresh rollouts and "
                                  "paired tests; beyond the paper"),
    "build-repertoire": ("build_repertoire.py", "a MAP-Elites map of diverse gaits for one "
                                                "robot (resumable, TensorBoard)"),
    "render": ("render.py", "filmstrip and limit cycles of one gait"),
    "report": ("library_report.py", "every library gait against random gaits, K replaced, "
                                    "its training fitness"),
    "coordination": ("coordination.py", "how fast each coupling pattern forms from random "
                                        "phases"),
    "urdf": ("generate_urdf.py", "hexapod URDFs with xacro, and each leg's kinematic "
                                 "features"),
    "validate": ("validate_models.py", "training variants compared on validation robots no "
                                       "library or test holds"),
}
SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def usage() -> str:
    width = max(map(len, JOBS))
    lines = ["usage: dcgait <job> [key=value ...]   (dcgait <job> --help: the job's settings)",
             "", "jobs:"]
    lines += [f"  {job:<{width}}  {what}" for job, (_, what) in JOBS.items()]
    lines += ["", "Examples:", "  dcgait infer robot=tall terrain.obstacle_height=0.03",
              "  dcgait reproduce stages=[paper] experiment=quick"]
    return "\n".join(lines)


def job_help(job: str, script: Path) -> str:
    """What the job does and its examples (the script's docstring, as ``dcgait`` commands)."""
    source = script.read_text()
    doc = ast.get_docstring(ast.parse(source)) or JOBS[job][1]
    doc = doc.replace(f"python scripts/{script.name}", f"dcgait {job}")
    return (f"dcgait {job}: {JOBS[job][1]}\n\n{doc}\n\nAny setting below can be overridden "
            f"as key=value (Hydra); config: conf/{_config_name(source, job)}.yaml\n\n"
            f"Settings (defaults):\n")


def _config_name(source: str, job: str) -> str:
    marker = 'config_name="'
    at = source.find(marker)
    return source[at + len(marker):source.index('"', at + len(marker))] if at >= 0 else job


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0 if argv else 2
    job, rest = argv[0], argv[1:]
    if job not in JOBS:
        print(f"error: dcgait {job}: no such job; choose one of {', '.join(JOBS)}",
              file=sys.stderr)
        return 2
    script = SCRIPTS / JOBS[job][0]
    if not script.is_file():
        print(f"error: dcgait {job}: {script} is missing; the jobs run from a clone of the "
              f"repository (pip install -e .)", file=sys.stderr)
        return 2
    if rest and rest[0] in ("-h", "--help"):
        print(job_help(job, script))
        rest = ["--cfg", "job"]  # then Hydra prints the job's settings with their defaults
    sys.path.insert(0, str(SCRIPTS))  # the scripts share scripts/_cli.py
    sys.argv = [str(script), *rest]
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as done:
        return done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
    return 0
