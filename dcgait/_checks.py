"""Small checks of configuration values, shared by every module that validates its settings."""

from __future__ import annotations


def is_int(value: object) -> bool:
    """Whether ``value`` is an integer and not a bool (``True`` is an ``int`` in Python, but a
    setting of ``true`` where a count belongs is a mistake)."""
    return isinstance(value, int) and not isinstance(value, bool)
