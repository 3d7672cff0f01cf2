"""Provenance that travels inside every artifact dcgait writes: config, seed, code revision."""

from __future__ import annotations

import datetime as _dt
import hashlib
import subprocess
from pathlib import Path

_REPO = Path(__file__).resolve().parent.parent


def git_revision() -> str:
    """``git describe``-style revision of the code (``<sha>`` plus ``-dirty`` if modified)."""
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=_REPO, capture_output=True,
                             text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=_REPO, capture_output=True, text=True, timeout=10).stdout
        return sha + ("-dirty" if dirty.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance(config: dict | None = None, seed: int | None = None, **extra) -> dict:
    """A JSON-able record: the resolved config, the seed, the git revision, the UTC date and
    the CPU kernels torch ran (``cpu_capability``, e.g. ``AVX2``: the same seed gives the same
    trained weights bit for bit only on the same kernels; ``ATEN_CPU_CAPABILITY=avx2`` in the
    environment picks them on a CPU that has more)."""
    import torch

    record = {"git_revision": git_revision(),
              "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
              "config": config or {},
              "cpu_capability": torch.backends.cpu.get_cpu_capability()}
    if seed is not None:
        record["seed"] = int(seed)
    record.update(extra)
    return record


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes: which data an artifact was made from."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
