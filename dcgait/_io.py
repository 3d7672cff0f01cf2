"""Small file helpers shared by the modules that write artifacts."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


def atomic_write(path: Path | str, write: Callable[[BinaryIO], None]) -> Path:
    """Run ``write`` on a temporary file beside ``path``, then rename it over ``path``.

    Readers only ever see a whole file, and a failed write leaves the previous one in place.
    Safe when several processes write the same path at once (pool workers rendering the same
    robot): each writes a uniquely named temporary file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, 0o644)  # mkstemp's files are private; artifacts are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_bytes(path: Path | str, data: bytes) -> Path:
    """:func:`atomic_write` of ``data``."""
    return atomic_write(path, lambda f: f.write(data))


def atomic_write_text(path: Path | str, text: str) -> Path:
    """:func:`atomic_write` of ``text`` (UTF-8)."""
    return atomic_write_bytes(path, text.encode())


def atomic_write_csv(path: Path | str, rows: list[dict]) -> Path:
    """:func:`atomic_write_text` of ``rows`` as CSV (the csv module's dialect): a column for
    every key of any row, in order of first appearance; a row without a key leaves it empty."""
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=list(dict.fromkeys(k for r in rows for k in r)),
                            restval="")
    writer.writeheader()
    writer.writerows(rows)
    return atomic_write_text(path, text.getvalue())
