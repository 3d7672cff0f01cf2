"""Shared by the scripts: turn a user error into one line on stderr and a non-zero exit."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

from omegaconf import OmegaConf

#: ``${data:library.json}`` in a config: the file shipped in dcgait/data, wherever the job
#: is run from.
DATA = Path(__file__).resolve().parent.parent / "dcgait" / "data"
OmegaConf.register_new_resolver("data", lambda name: str(DATA / name), replace=True)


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


def expanded_model(path, *overrides: str):
    """The expanded model's checkpoint at ``path``, trained first if it is missing or stale.

    The expanded model is not shipped (25 MB of weights the shipped libraries reproduce
    bit for bit in ~10 s): the first job that needs it runs ``scripts/train.py --config-name
    train_expanded`` (with ``overrides``) and moves its ``model.pt`` to ``path`` atomically.
    A checkpoint is stale when a library file it recorded (``library_sha256``) has changed
    or, without ``overrides``, when it did not learn from every shipped library — so an old
    model never outlives the data it was trained on.
    """
    import os
    import subprocess
    import tempfile
    from pathlib import Path

    from dcgait.library import ADAPTED_LIBRARY, EXPANDED_LIBRARY, BehaviorLibrary, cpg_mismatch

    for library in (EXPANDED_LIBRARY, ADAPTED_LIBRARY):
        reason = cpg_mismatch(BehaviorLibrary.load(library)) if library.is_file() else None
        if reason:
            print(f"warning: {library.name}: {reason}; the expanded model learns gaits of "
                  f"another CPG until it is rebuilt (scripts/build_library.py "
                  f"library={'expanded' if library == EXPANDED_LIBRARY else 'adapted'})",
                  file=sys.stderr)
    path = Path(path)
    if path.is_file():
        reason = _stale(path, expect_shipped=not overrides)
        if reason is None:
            return path
        print(f"{path} is stale ({reason}): retraining the expanded model (about 20 s) ...",
              file=sys.stderr)
    else:
        print(f"{path} is missing: training the expanded model (about 20 s) ...",
              file=sys.stderr)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent) as run:
        train = [sys.executable, str(Path(__file__).with_name("train.py")), "--config-name",
                 "train_expanded", f"hydra.run.dir={run}", *overrides]
        done = subprocess.run(train, capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parent.parent)
        if done.returncode != 0:
            raise ValueError(f"training the expanded model failed: "
                             f"{done.stderr.strip().splitlines()[-1:]}")
        os.replace(Path(run) / "model.pt", path)
    return path


def _stale(path, expect_shipped: bool) -> str | None:
    """Why the checkpoint at ``path`` no longer matches its libraries, or None."""
    from pathlib import Path

    import torch

    from dcgait.library import ADAPTED_LIBRARY, DEFAULT_LIBRARY, EXPANDED_LIBRARY
    from dcgait.provenance import file_sha256

    # Only the provenance is needed, and the caller loads the model next: map the file
    # instead of reading its 25 MB of weights twice. An unreadable file is rebuilt too.
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
        recorded = payload.get("provenance", {}).get("library_sha256")
    except Exception:  # torch raises many types for a damaged file; all mean "rebuild it"
        return "it is unreadable"
    if not isinstance(recorded, dict):
        return "it records no library digests"
    for name, digest in recorded.items():
        if not Path(name).is_file() or file_sha256(name) != digest:
            return f"{Path(name).name} changed"
    if expect_shipped:
        missing = {str(p) for p in (DEFAULT_LIBRARY, EXPANDED_LIBRARY, ADAPTED_LIBRARY)} - set(
            recorded)
        if missing:
            return f"it did not learn from {sorted(Path(p).name for p in missing)}"
    return None
