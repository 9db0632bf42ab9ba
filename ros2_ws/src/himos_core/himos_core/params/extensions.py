"""The parameter file's sections beyond the paper: HIMoS+ (issue 36) and a fleet of vehicles (issue 38)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from himos_core.params.checks import ParamError, integer_at_least, positive
from himos_core.params.planners import GP_PRIOR_MODES, REWARD_MODES, T_LOCAL_MODES, TIMEOUT_MODES


@dataclass(frozen=True)
class HimosPlusParams:
    """HIMoS+ (issue 36, beyond the paper): which of the global planner's modes and which local
    horizon the ``himos_plus`` planner flies (hierarchy.HimosPlus); the defaults are the tuned choice
    (the parameter file's ``himos_plus`` section, which holds the tables).  The fields mirror
    :class:`GlobalPlannerParams`' ``reward_mode``, ``gp_prior_mode``, ``t_local_mode`` and
    ``timeout_mode``; ``h_fixed`` > 0 flies H = h_fixed steps every cycle (0: the paper's
    adaptive H = T_local / dt within [h_min, h_max])."""

    reward_mode: str = "unsampled"
    gp_prior_mode: str = "fixed"
    t_local_mode: str = "dynamics"
    timeout_mode: str = "keep"
    h_fixed: int = 0

    def check(self) -> None:
        for name, modes in (("reward_mode", REWARD_MODES), ("gp_prior_mode", GP_PRIOR_MODES),
                            ("t_local_mode", T_LOCAL_MODES), ("timeout_mode", TIMEOUT_MODES)):
            if getattr(self, name) not in modes:
                raise ParamError(f"himos_plus.{name} must be one of {', '.join(map(repr, modes))}, "
                                 f"got {getattr(self, name)!r}")
        integer_at_least("himos_plus.h_fixed", self.h_fixed, 0)


@dataclass(frozen=True)
class FleetParams:
    """Several vehicles over one belief (issue 38; himos_planning/fleet.py, himos_sim/runner/fleet.py).

    ``d_sep`` [m]: the least distance two vehicles may come to each other (start poses closer than
    it are refused; the result records ``min_separation_m``).  ``route_discount``: the reward
    factor of a region on another vehicle's planned route beyond its v_next (that vehicle may
    re-plan before it gets there); another vehicle's v_next itself is taken (factor 0)."""

    d_sep: float = 3.0
    route_discount: float = 0.5

    def check(self) -> None:
        positive("fleet.d_sep", self.d_sep)
        if not (math.isfinite(self.route_discount) and 0.0 <= self.route_discount <= 1.0):
            raise ParamError(f"fleet.route_discount must be in [0, 1], got {self.route_discount!r}")
