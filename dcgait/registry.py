"""The models the jobs use, and when a checkpoint no longer matches its data.

The paper's model (``dcgait/data/model.pt``) is shipped. The expanded model is not (25 MB of
weights the shipped libraries reproduce bit for bit in ~20 s): :func:`expanded_model` trains
it on first use and again whenever a library it learned from has changed (:func:`stale`),
into the user's dcgait folder (:func:`user_home`), never into the installed package.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import torch

from .library import (
    ADAPTED_LIBRARY,
    DEFAULT_LIBRARY,
    EXPANDED_LIBRARY,
    BehaviorLibrary,
    cpg_mismatch,
)
from .provenance import file_sha256

__all__ = ["DEFAULT_MODEL", "EXPANDED_MODEL", "expanded_model", "stale", "user_home"]

def user_home() -> Path:
    """Where dcgait keeps what it trains or builds on first use: ``$DCGAIT_HOME``, else
    ``~/.dcgait``."""
    return Path(os.environ.get("DCGAIT_HOME") or Path.home() / ".dcgait")


#: The models: the shipped one (the paper's library and features) and the expanded one (the
#: paper's and the expanded library, damage features; conf/train_expanded.yaml).
DEFAULT_MODEL = Path(__file__).resolve().parent / "data" / "model.pt"
EXPANDED_MODEL = user_home() / "model_expanded.pt"


def expanded_model(path, *overrides: str):
    """The expanded model's checkpoint at ``path``, trained first if it is missing or stale.

    The expanded model is not shipped (25 MB of weights the shipped libraries reproduce
    bit for bit in ~10 s): the first job that needs it runs ``dcgait train --config-name
    train_expanded`` (with ``overrides``) and moves its ``model.pt`` to ``path`` atomically.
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
        train = [sys.executable, "-m", "dcgait.jobs.train", "--config-name", "train_expanded",
                 f"hydra.run.dir={run}", *overrides]
        done = subprocess.run(train, capture_output=True, text=True)
        if done.returncode != 0:
            raise ValueError(f"training the expanded model failed: "
                             f"{done.stderr.strip().splitlines()[-1:]}")
        os.replace(Path(run) / "model.pt", path)
    return path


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
    for name, digest in recorded.items():
        if not Path(name).is_file() or file_sha256(name) != digest:
            return f"{Path(name).name} changed"
    if expect_shipped:
        missing = {str(p) for p in (DEFAULT_LIBRARY, EXPANDED_LIBRARY, ADAPTED_LIBRARY)} - set(
            recorded)
        if missing:
            return f"it did not learn from {sorted(Path(p).name for p in missing)}"
    return None
