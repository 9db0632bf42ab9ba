"""The parameter file's one error type, and the range check the sections share.

Every section's ``check()`` raises :class:`ParamError` with one line that names the key and the
problem; :func:`himos_core.params.load_params` adds the file's name.
"""
from __future__ import annotations

import math


class ParamError(ValueError):
    """A parameter file or value is invalid; the message is one line naming the problem."""


def integer_at_least(key: str, value, low: int) -> None:
    """``key``'s ``value`` must be an integer (a bool is not one) of at least ``low``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ParamError(f"{key} must be an integer >= {low}, got {value!r}")


def positive(key: str, value: float) -> None:
    """``key``'s ``value`` must be a positive finite number."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParamError(f"{key} must be a positive finite number, got {value!r}")
