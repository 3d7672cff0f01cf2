"""Shared by the jobs: turn a user error into one line on stderr and a non-zero exit."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

from omegaconf import OmegaConf

# ``${data:library.json}`` in a config, the file shipped in dcgait/data: the registry's resolver
from dcgait import registry  # noqa: F401


def exit_on_user_error(main):
    """Wrap a Hydra task: ValueError/FileNotFoundError/KeyError print ``error: ...`` and exit 2.

    These are the errors dcgait raises for bad input (lengths, library files, checkpoints,
    parameters); anything else is a bug and keeps its traceback.
    """

    @functools.wraps(main)
    def wrapped(*args, **kwargs):
        try:
            return main(*args, **kwargs)
        except (ValueError, FileNotFoundError, KeyError) as e:
            message = e.args[0] if isinstance(e, KeyError) and e.args else e
            print(f"error: {message}", file=sys.stderr)
            _remove_empty_run_dir()
            sys.exit(2)
        except KeyboardInterrupt:
            print("interrupted: workers stopped; long jobs resume from their checkpoints when "
                  "the same command is run again", file=sys.stderr)
            sys.exit(130)

    return wrapped


def _remove_empty_run_dir() -> None:
    """A rejected run leaves no output folder: remove the Hydra run directory when it holds
    nothing but Hydra's own ``.hydra/`` and empty logs (and the two folders above it while
    they are then empty: ``outputs/<date>/``)."""
    import shutil

    from hydra.core.hydra_config import HydraConfig

    try:
        run = Path(HydraConfig.get().runtime.output_dir)
    except ValueError:  # not inside a Hydra app
        return
    if not run.is_dir() or any(f.name != ".hydra" and not (f.suffix == ".log"
                                                          and f.stat().st_size == 0)
                               for f in run.iterdir()):
        return
    shutil.rmtree(run)
    for parent in (run.parent, run.parent.parent):
        try:
            parent.rmdir()
        except OSError:
            break


def sim_config(cfg):
    """``SimConfig`` from the ``sim`` and ``cpg`` groups of a Hydra config."""
    from dcgait.sim import SimConfig

    return SimConfig(**OmegaConf.to_container(cfg.sim, resolve=True),
                     cpg=OmegaConf.to_container(cfg.cpg, resolve=True))


def evaluator(cfg, config):
    """The evaluator of the ``evaluator`` group (``serial``, ``pool`` or ``ray``)."""
    from dcgait.evaluators import make_evaluator

    options = OmegaConf.to_container(cfg.evaluator, resolve=True)
    return make_evaluator(options.pop("kind"), config, **options)


def terrain(cfg, **overrides):
    from dcgait.sim import Terrain

    return Terrain(**{**OmegaConf.to_container(cfg.terrain, resolve=True), **overrides})
