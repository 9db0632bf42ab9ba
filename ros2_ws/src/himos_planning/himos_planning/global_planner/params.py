"""Parameters of the Global Planner (HIMoS Sec. IV, Alg. 1, Tab. I).

:class:`GlobalPlannerParams` lives with the other sections in :mod:`himos_core.params` (in
:mod:`~himos_core.params.planners`, with the local planner's): one schema and one parser for the
one parameter file, whose ``global_planner:`` block says why each value.  :func:`global_params_from_dict` is that parser applied to the block.
"""
from __future__ import annotations

from typing import Any

from himos_core.params import ParamError, section_from_dict
from himos_core.params.planners import GlobalPlannerParams

__all__ = ["GlobalPlannerParams", "global_params_from_dict", "ParamError"]


def global_params_from_dict(data: Any) -> GlobalPlannerParams:
    """Validate the ``global_planner:`` mapping (or a whole parsed file holding it) into
    :class:`GlobalPlannerParams`; unknown keys, wrong types and out-of-range values raise
    :class:`ParamError` with one line naming the key."""
    return section_from_dict("global_planner", data)
