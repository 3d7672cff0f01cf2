"""Small checks of configuration values, shared by every module that validates its settings."""

from __future__ import annotations


def is_int(value: object) -> bool:
    """Whether ``value`` is an integer and not a bool (``True`` is an ``int`` in Python, but a
    setting of ``true`` where a count belongs is a mistake)."""
    return isinstance(value, int) and not isinstance(value, bool)


def is_count(value: object, low: int) -> bool:
    """Whether ``value`` is an integer (not a bool) of at least ``low``."""
    return is_int(value) and value >= low


def is_number(value: object, positive: bool = False) -> bool:
    """Whether ``value`` is a finite real (not a bool), positive or non-negative."""
    import math

    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value) and (value > 0 if positive else value >= 0)
