"""The models the jobs use, and when a checkpoint no longer matches its data.

The paper's model (``dcgait/data/model.pt``) is shipped. The expanded model is not (25 MB of
weights the shipped libraries reproduce bit for bit in ~20 s): :func:`expanded_model` trains
it on first use and again whenever a library it learned from has changed (:func:`stale`),
into the user's dcgait folder (:func:`user_home`), never into the installed package.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import torch
from omegaconf import OmegaConf

from .library import (
    ADAPTED_LIBRARY,
    DEFAULT_LIBRARY,
    EXPANDED_LIBRARY,
    BehaviorLibrary,
    cpg_mismatch,
)
from .provenance import file_sha256

__all__ = ["DATA", "DEFAULT_MODEL", "DEFAULT_MODES", "EXPANDED_MODEL", "compose",
           "expanded_model", "load_model", "stale", "user_home"]

#: The shipped data folder: ``${data:library.json}`` in a config is its file, wherever the job
#: is run from.
DATA = Path(__file__).resolve().parent / "data"
OmegaConf.register_new_resolver("data", lambda name: str(DATA / name), replace=True)
#: The jobs' configs.
CONF = Path(__file__).resolve().parent / "conf"


def user_home() -> Path:
    """Where dcgait keeps what it trains or builds on first use: ``$DCGAIT_HOME``, else
    ``~/.dcgait``."""
    return Path(os.environ.get("DCGAIT_HOME") or Path.home() / ".dcgait")


#: The models: the shipped one (the paper's library and features) and the expanded one (the
#: paper's and the expanded library, damage features; conf/train_expanded.yaml).
DEFAULT_MODEL = DATA / "model.pt"
EXPANDED_MODEL = user_home() / "model_expanded.pt"
#: The gait-mode model of the paper's library (``dcgait train model=modes``).
DEFAULT_MODES = DATA / "modes.pt"


def load_model(path, spec=None) -> tuple:
    """``(model, provenance)`` of a factor-graph checkpoint or a gait-mode model file, by
    the file's own format (:func:`~dcgait.factor_graph.load_checkpoint`,
    :func:`~dcgait.gait_modes.load_modes`, ``spec`` the features the caller expects); either
    raises one line for a bad file."""
    from .factor_graph import load_checkpoint
    from .gait_modes import is_modes_file, load_modes

    return (load_modes if is_modes_file(path) else load_checkpoint)(path, spec)


def expanded_model(path, *overrides: str):
    """The expanded model's checkpoint at ``path``, trained first if it is missing or stale.

    The expanded model is not shipped (25 MB of weights the shipped libraries reproduce
    bit for bit in ~10 s): the first job that needs it trains it as ``dcgait train
    --config-name train_expanded`` (with ``overrides``) would, in this process
    (:func:`dcgait.training.train_from_config`), and moves its ``model.pt`` to ``path``
    atomically.
    A checkpoint is stale when a library file it recorded (``library_sha256``) has changed
    or, without ``overrides``, when it did not learn from every shipped library — so an old
    model never outlives the data it was trained on.
    """
    for library in (EXPANDED_LIBRARY, ADAPTED_LIBRARY):
        reason = cpg_mismatch(BehaviorLibrary.load(library)) if library.is_file() else None
        if reason:
            print(f"warning: {library.name}: {reason}; the expanded model learns gaits of "
                  f"another CPG until it is rebuilt (dcgait build-library "
                  f"library={'expanded' if library == EXPANDED_LIBRARY else 'adapted'})",
                  file=sys.stderr)
    path = Path(path)
    if path.is_file():
        reason = stale(path, expect_shipped=not overrides)
        if reason is None:
            return path
        print(f"{path} is stale ({reason}): retraining the expanded model (about 20 s) ...",
              file=sys.stderr)
    else:
        print(f"{path} is missing: training the expanded model (about 20 s) ...",
              file=sys.stderr)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent) as run:
        os.replace(_train_expanded(overrides, run), path)
    return path


def _train_expanded(overrides: Sequence[str], out: str) -> Path:
    """:func:`~dcgait.training.train_from_config` of ``train_expanded`` with ``overrides`` on
    the config's ``torch_threads`` (training is many small ops, fastest on one thread), the
    caller's thread count restored after."""
    from .training import train_from_config

    threads = torch.get_num_threads()
    try:
        config = compose("train_expanded", overrides)
        torch.set_num_threads(config.get("torch_threads") or threads)
        return train_from_config(config, out)[0]
    except (ValueError, FileNotFoundError, KeyError) as e:
        raise ValueError(f"training the expanded model failed: {e}") from None
    finally:
        torch.set_num_threads(threads)


def compose(config_name: str, overrides: Sequence[str] = ()) -> dict:
    """A job's config (``dcgait/conf/<config_name>.yaml`` with Hydra ``overrides``) resolved to
    plain data, as the job sees its own (``${hydra:runtime.cwd}`` the working directory); also
    inside a running Hydra app, whose global state is put back after.

    Raises:
        ValueError: one line, for an override that does not compose.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig
    from hydra.errors import HydraException
    from omegaconf import open_dict
    from omegaconf.errors import OmegaConfBaseException

    running, running_config = GlobalHydra.instance().hydra, HydraConfig.instance().cfg
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(str(CONF), version_base=None):
            cfg = hydra_compose(config_name, list(overrides), return_hydra_config=True)
        HydraConfig.instance().set_config(cfg)  # what ${hydra:...} reads
        with open_dict(cfg):
            del cfg["hydra"]
        return OmegaConf.to_container(cfg, resolve=True)
    except (HydraException, OmegaConfBaseException) as e:
        raise ValueError(f"{config_name}: {str(e).strip().splitlines()[0]}") from None
    finally:
        GlobalHydra.instance().hydra = running
        HydraConfig.instance().cfg = running_config


def stale(path, expect_shipped: bool) -> str | None:
    """Why the checkpoint at ``path`` no longer matches its libraries, or None."""
    # Only the provenance is needed, and the caller loads the model next: map the file
    # instead of reading its 25 MB of weights twice. An unreadable file is rebuilt too.
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
        recorded = payload.get("provenance", {}).get("library_sha256")
    except Exception:  # torch raises many types for a damaged file; all mean "rebuild it"
        return "it is unreadable"
    if not isinstance(recorded, dict):
        return "it records no library digests"
    if expect_shipped:
        # by content, not path: a model cached by another clone of the same data (even one
        # deleted since) still holds; a shipped library edited since is one it did not learn
        shipped = {p.name: file_sha256(p)
                   for p in (DEFAULT_LIBRARY, EXPANDED_LIBRARY, ADAPTED_LIBRARY)}
        learned = set(recorded.values())
        missing = sorted(name for name, digest in shipped.items() if digest not in learned)
        if missing:
            return f"it did not learn from {missing}"
        if learned - set(shipped.values()):
            return "it learned from other libraries too"
        return None
    for name, digest in recorded.items():
        if not Path(name).is_file() or file_sha256(name) != digest:
            return f"{Path(name).name} changed"
    return None
