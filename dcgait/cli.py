"""``dcgait <job> [overrides]``: one command for the jobs in :mod:`dcgait.jobs`.

Each job is a Hydra app (its config in ``dcgait/conf``); this front end checks the overrides
against the job's config (a mistyped key is one line naming the nearest valid one, exit 2),
names the command after the job and runs it with the rest of the command line, so
``dcgait infer robot=tall`` is ``python -m dcgait.jobs.infer robot=tall``. Everything ships
in the package: ``pip install dcgait`` gives working jobs in any folder.
"""

from __future__ import annotations

import ast
import difflib
import runpy
import sys
from pathlib import Path

#: job -> (module in dcgait.jobs, its config in dcgait/conf, what it does)
JOBS = {
    "infer": ("infer", "infer", "gaits for a robot and terrain: the model's beams and the "
                                "library's nearest gaits judged by rollouts, the table "
                                "(beams.json); about a minute"),
    "adapt": ("adapt", "adapt", "adapt a gait to a robot in a few trials (ask/tell Bayesian "
                                "optimization over a prior): adapt.json, adapt.png; minutes"),
    "adapt-study": ("adapt_study", "adapt_study", "every adaptation arm on the damage set, "
                                                  "judged on fresh rollouts (resumable); "
                                                  "about an hour"),
    "adapt-transfer": ("adapt_study", "adapt_transfer", "every adaptation arm on robots "
                                                        "and heights no library holds, "
                                                        "against the GA from scratch "
                                                        "(resumable); hours"),
    "train": ("train", "train", "train the factor graph on a library (model.pt, TensorBoard); "
                                "seconds"),
    "export": ("export", "export", "TorchScript and torch.export artifacts for the robot; "
                                   "seconds"),
    "build-library": ("build_library", "build_library", "the GA runs of a behavior library "
                                                        "(resumable); the paper's: ~70 min"),
    "reproduce": ("reproduce", "reproduce", "the paper's Figs. 5-6 with baselines, fresh "
                                            "rollouts and paired tests; beyond the paper; "
                                            "the default run: hours (experiment=quick: "
                                            "minutes)"),
    "build-repertoire": ("build_repertoire", "build_repertoire", "a MAP-Elites map of diverse "
                                                                 "gaits for one robot "
                                                                 "(resumable, TensorBoard); "
                                                                 "about an hour"),
    "damage-rollouts": ("damage_rollouts", "damage_rollouts", "a repertoire's gaits rolled "
                                                             "out on every damaged robot "
                                                             "(resumable); ~15 min"),
    "render": ("render", "render", "filmstrip and limit cycles of one gait; seconds"),
    "report": ("library_report", "library_report", "every library gait against random gaits, "
                                                   "K replaced, its training fitness; ~10 min"),
    "coordination": ("coordination", "coordination", "how fast each coupling pattern forms "
                                                     "from random phases; a minute"),
    "urdf": ("generate_urdf", "generate_urdf", "hexapod URDFs with xacro, and each leg's "
                                               "kinematic features; seconds"),
    "validate": ("validate_models", "validate_models", "training variants compared on "
                                                       "validation robots no library or test "
                                                       "holds; minutes"),
}
PACKAGE = Path(__file__).resolve().parent
CONF = PACKAGE / "conf"


def usage() -> str:
    width = max(map(len, JOBS))
    lines = ["usage: dcgait <job> [key=value ...]   (dcgait <job> --help: the job's settings)",
             "", "jobs:"]
    lines += [f"  {job:<{width}}  {what}" for job, (_, _, what) in JOBS.items()]
    lines += ["", "Examples:", "  dcgait infer robot=tall terrain.obstacle_height=0.03",
              "  dcgait adapt robot=normal 'damage=[LM:missing]' adapt.trials=16",
              "  dcgait reproduce stages=[paper] experiment=quick"]
    return "\n".join(lines)


def job_help(job: str) -> str:
    """What the job does, its examples (the module's docstring) and every setting with its
    comment: the job's config file and the config-group files it selects by default."""
    module, config, what = JOBS[job]
    source = (PACKAGE / "jobs" / f"{module}.py").read_text()
    doc = ast.get_docstring(ast.parse(source)) or what
    files = [CONF / f"{config}.yaml"]
    files += [CONF / group / f"{option}.yaml" for group, option in _defaults(files[0])
              if (CONF / group / f"{option}.yaml").is_file()]
    settings = [f"# --- {f.relative_to(CONF)}\n{f.read_text().rstrip()}" for f in files]
    return (f"dcgait {job}: {what}\n\n{doc}\n\nAny setting below can be overridden as "
            f"key=value (Hydra), a config group by its option (e.g. robot=tall).\n\n"
            f"Settings (defaults), with their comments:\n\n" + "\n\n".join(settings))


def _defaults(path: Path) -> list[tuple[str, str]]:
    """The (group, option) pairs of a config file's defaults list."""
    import yaml

    entries = (yaml.safe_load(path.read_text()) or {}).get("defaults", [])
    return [(k.removeprefix("override ").strip("/"), v) for e in entries if isinstance(e, dict)
            for k, v in e.items() if isinstance(v, str) and not k.startswith("override hydra")]


def check_overrides(config: str, overrides: list[str]) -> str | None:
    """Compose ``config`` with ``overrides`` as the job would: None when it composes, else
    one line naming the bad override and, for a mistyped key, the nearest valid one."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf import OmegaConf

    mine = [o for o in overrides if not o.startswith(("hydra.", "hydra/", "+hydra"))]
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(str(CONF), version_base=None):
            try:
                compose(config, overrides=mine)
                return None
            except HydraException as error:
                keys = _keys(OmegaConf.to_container(compose(config), resolve=False))
                return _one_line(str(error), mine, keys)
    finally:
        GlobalHydra.instance().clear()


def _keys(node, prefix: str = "") -> list[str]:
    if not isinstance(node, dict):
        return [prefix.rstrip(".")]
    found = [prefix.rstrip(".")] if prefix else []
    for k, v in node.items():
        found += _keys(v, f"{prefix}{k}.")
    return found


def _one_line(message: str, overrides: list[str], keys: list[str]) -> str:
    """Hydra's several lines as one, with the nearest valid key of a mistyped one."""
    for override in overrides:
        key = override.split("=", 1)[0].lstrip("+~")
        if f"'{key}'" in message or f"'{key.split('.')[0]}'" in message.split("\n")[0]:
            near = difflib.get_close_matches(key, keys, n=1, cutoff=0.6)
            if "Could not override" in message or "not in struct" in message:
                hint = f"; did you mean {near[0]}?" if near else "; see dcgait <job> --help"
                return f"{override}: no setting {key!r}{hint}"
    lines = message.strip().splitlines()
    options = []
    for i, line in enumerate(lines):
        if line.startswith("Available options"):
            for option in lines[i + 1:]:
                if not option.startswith("\t"):
                    break
                options.append(option.strip())
    return lines[0] + (f" (options: {', '.join(options)})" if options else "")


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
    module, config, _ = JOBS[job]
    if rest and rest[0] in ("-h", "--help"):
        print(job_help(job))
        return 0
    flags = [a for a in rest if a.startswith("-")]
    if not flags:  # a multirun's sweeps and Hydra's own flags are Hydra's to check
        problem = check_overrides(config, rest)
        if problem:
            print(f"error: dcgait {job}: {problem}", file=sys.stderr)
            return 2
    # a job whose config is not its module's default one is told which
    named = [] if config == module else ["--config-name", config]
    sys.argv = [f"dcgait {job}", *named, *rest]
    try:
        runpy.run_module(f"dcgait.jobs.{module}", run_name="__main__", alter_sys=True)
    except SystemExit as done:
        return done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
    return 0
