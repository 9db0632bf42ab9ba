"""Parameters of the Global Planner (HIMoS Sec. IV, Alg. 1, Tab. I).

:class:`GlobalPlannerParams` lives with the other sections in :mod:`himos_sim.params` (one
schema for the one parameter file, whose ``global_planner:`` block says why each value); the
values the paper gives (Tab. I) are the defaults.
:func:`global_params_from_dict` validates a parsed YAML mapping with one-line
:class:`~himos_sim.params.ParamError` messages naming the key.
"""
from __future__ import annotations

import dataclasses
from dataclasses import fields
from typing import Any, Mapping

from himos_sim.params import GlobalPlannerParams, ParamError

__all__ = ["GlobalPlannerParams", "global_params_from_dict", "ParamError"]

_PREFIX = "global_planner"


def global_params_from_dict(data: Mapping[str, Any] | None) -> GlobalPlannerParams:
    """Validate the ``global_planner:`` mapping into :class:`GlobalPlannerParams`.

    ``data`` is the content of the block (``{"beta": 0.6, ...}``); a whole parsed parameter file
    with a top-level ``global_planner`` key is accepted too (other top-level keys are ignored
    then).  Missing keys take the defaults; unknown keys, wrong types and out-of-range values
    raise :class:`ParamError` with one line naming the key.
    """
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ParamError(f"{_PREFIX} must be a mapping, got {type(data).__name__}")
    if _PREFIX in data:
        data = data[_PREFIX]
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ParamError(f"{_PREFIX} must be a mapping, got {type(data).__name__}")
    default = GlobalPlannerParams()
    kinds = {f.name: type(getattr(default, f.name)) for f in fields(default)}
    unknown = sorted(str(k) for k in set(data) - set(kinds))
    if unknown:
        raise ParamError(f"unknown key {_PREFIX}.{unknown[0]} (known: {', '.join(kinds)})")
    values: dict[str, Any] = {}
    for name, value in data.items():
        key = f"{_PREFIX}.{name}"
        if kinds[name] is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParamError(f"{key} must be an integer, got {value!r}")
            values[name] = int(value)
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParamError(f"{key} must be a number, got {value!r}")
            values[name] = float(value)
    params = dataclasses.replace(default, **values)
    params.check()
    return params
