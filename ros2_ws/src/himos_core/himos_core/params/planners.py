"""The parameter file's sections for HIMoS's two planners: global (Sec. IV, Alg. 1) and local (Sec. V).

The values of Tab. I (macro / micro region 4 / 2 m, c = 6, beta = 0.6; the weights [1, 10, 5],
delta = 0.8, N_exec = 4) and those the paper leaves open; the parameter file's comments say why
each value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from himos_core.params.checks import ParamError, integer_at_least, positive


@dataclass(frozen=True)
class LocalPlannerParams:
    """Sec. V: weights of Tab. I and the values the paper leaves open (see the YAML comments)."""

    w_sub: float = 1.0
    w_search: float = 10.0
    w_samp: float = 5.0
    delta: float = 0.8
    n_exec: int = 4
    pool_factor: int = 4
    gamma_d: float = 4.0
    gamma_a: float = 20.0
    epsilon: float = 0.1
    eta_down: float = 1.0
    lambda_samp: float = 1.0
    d_floor: float = 0.25
    h_max: int = 60
    h_min: int = 8
    w_energy: float = 0.1
    w_jerk: float = 0.1
    w_terminal: float = 1.0
    cull_sigmas: float = 14.0
    work_budget: float = 8.0e5
    max_wall_time: float = 3.0
    max_iter: int = 100
    tol: float = 1e-4

    def check(self) -> None:
        for name in ("w_sub", "w_search", "w_samp", "w_energy", "w_jerk", "w_terminal"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ParamError(f"local_planner.{name} must be a non-negative number, got {getattr(self, name)}")
        for name in ("gamma_d", "gamma_a", "epsilon", "eta_down", "lambda_samp", "d_floor", "cull_sigmas",
                     "max_wall_time", "tol"):
            positive(f"local_planner.{name}", getattr(self, name))
        if not (math.isfinite(self.work_budget) and self.work_budget >= 0):
            raise ParamError(f"local_planner.work_budget must be a non-negative number (0 = off), "
                             f"got {self.work_budget}")
        if not 0.0 < self.delta < 1.0:
            raise ParamError(f"local_planner.delta must be in (0, 1), got {self.delta}")
        for name in ("n_exec", "pool_factor", "h_max", "h_min", "max_iter"):
            v = getattr(self, name)
            if v != int(v) or v < 1:
                raise ParamError(f"local_planner.{name} must be a positive integer, got {v}")
        if not self.n_exec <= self.h_min <= self.h_max:
            raise ParamError(
                f"local_planner: n_exec <= h_min <= h_max required, got {self.n_exec}, {self.h_min}, {self.h_max}")


_GP_PREFIX = "global_planner"
#: ``global_planner.t_local_mode``: Alg. 1's c-rule (the paper, the default) or the vehicle-model rule
#: of issue 26 (the paper's Sec. VII future work).
T_LOCAL_MODES = ("paper", "dynamics")
#: Beyond the paper (issue 36, HIMoS+; himos_planning/global_planner/unsampled.py).
REWARD_MODES = ("paper", "unsampled")
GP_PRIOR_MODES = ("fixed", "empirical")
TIMEOUT_MODES = ("drop", "keep")


@dataclass(frozen=True)
class GlobalPlannerParams:
    """Global Planner settings.  Lengths in m, times in s.

    Graph (Sec. IV-A)
        ``macro_size`` / ``micro_size``: side of the macro / micro regions (Tab. I: 4 m / 2 m);
        a macro region splits into 2 x 2 micro regions, so ``macro_size == 2 * micro_size``.
        ``split_threshold``: ``IsBlockObserved`` is true when the mean Bernoulli variance
        B^S (1 - B^S) over the macro region's cells is *strictly below* this value.
    GP (Sec. IV-B)
        Squared-exponential kernel ``k(p, q) = gp_signal_variance exp(-|p - q|^2 / (2 l^2))``
        with ``l = gp_length_scale``; constant prior mean ``gp_prior_mean`` (subtracted from
        rho before the solve and added back); ``gp_jitter`` is added to the diagonal of K + R.
    Reward and OP (Sec. IV-C, Eq. 5)
        ``beta``: UCB weight (Tab. I: 0.6).  ``c``: time-allocation factor, D_rem = T_rem / c,
        T_local = c ||e_next|| (Tab. I: 6).  ``t_local_min``: floor on T_local when v_next is
        (almost) under the vehicle.
    Local time budget (issue 26)
        ``t_local_mode``: ``"paper"`` (Alg. 1: D_rem = T_rem / c, T_local = c ||e_next|| with
        ``t_local_min``; the default) or ``"dynamics"`` (T_local = the vehicle's reach time to
        v_next's region + the dwell its expected unsampled targets need, and the OP's route cost
        in seconds under the budget T_rem; ``global_planner/time_budget.py``).
    Beyond the paper (issue 36; the ``himos_plus`` section picks them, ``himos`` keeps the paper's)
        ``reward_mode``: ``"paper"`` (Eq. 5) or ``"unsampled"`` (a region's expected targets not
        yet under the DLC, plus beta sigma in the same unit).  ``gp_prior_mode``: ``"fixed"``
        (``gp_prior_mean``) or ``"empirical"`` (the mean observed substrate density).
        ``timeout_mode``: ``"drop"`` (Alg. 1 as the paper flies it: a region whose T_local ran out is
        visited) or ``"keep"`` (it stays in the OP, its reward scaled by the share of it the DLC has
        not seen, until its second timeout).
    HasReached
        The vehicle has reached v_next when it enters its region: ``max(|dx|, |dy|) <=
        max(reach_radius_factor * half_size, reach_min_radius)`` (dx, dy = p - v_next).
    ILS (SolveOP)
        ``grasp_starts`` randomised greedy constructions (the first one pure greedy), each with
        a restricted candidate list of the ``grasp_rcl_size`` best reward / insertion-cost
        ratios; then at most ``ils_max_iterations`` perturbation + local-search rounds, stopping
        after ``ils_patience`` rounds without improvement or once ``ils_work_budget`` million
        cost-matrix entries have been evaluated (a deterministic CPU-time proxy: small
        instances run all rounds, 700-node ones a few dozen); ``perturb_max`` is the largest
        number of nodes a perturbation drops.  ``ils_time_cap`` is a wall-clock safety stop
        (results are deterministic as long as it does not bind).
    ``seed``: default ILS seed when :class:`GlobalPlanner` is built without one; every
        ``plan()`` call draws from a fresh generator seeded with it, so a call's result depends
        only on its inputs and the graph state.
    """

    # graph (Tab. I)
    macro_size: float = 4.0
    micro_size: float = 2.0
    split_threshold: float = 0.10
    # GP
    gp_length_scale: float = 4.0
    gp_signal_variance: float = 0.25
    gp_prior_mean: float = 0.0
    gp_jitter: float = 1e-8
    # reward / OP (Tab. I)
    beta: float = 0.6
    c: float = 6.0
    t_local_min: float = 12.0
    t_local_mode: str = "paper"
    reward_mode: str = "paper"
    gp_prior_mode: str = "fixed"
    timeout_mode: str = "drop"
    # HasReached
    reach_radius_factor: float = 1.0
    reach_min_radius: float = 0.5
    # ILS
    grasp_starts: int = 2
    grasp_rcl_size: int = 3
    ils_max_iterations: int = 200
    ils_patience: int = 50
    perturb_max: int = 4
    ils_work_budget: float = 15.0
    ils_time_cap: float = 0.3
    seed: int = 0

    def check(self) -> None:
        """Raise :class:`ParamError` (one line, naming the key) if a value is invalid."""
        for name in ("macro_size", "micro_size", "gp_length_scale", "gp_signal_variance", "c",
                     "reach_radius_factor", "ils_work_budget", "ils_time_cap"):
            _gp_positive(name, getattr(self, name))
        for name in ("beta", "gp_jitter", "t_local_min", "reach_min_radius"):
            _gp_non_negative(name, getattr(self, name))
        if self.t_local_mode not in T_LOCAL_MODES:
            raise ParamError(f"{_GP_PREFIX}.t_local_mode must be one of {', '.join(map(repr, T_LOCAL_MODES))}, "
                             f"got {self.t_local_mode!r}")
        for name, modes in (("reward_mode", REWARD_MODES), ("gp_prior_mode", GP_PRIOR_MODES),
                            ("timeout_mode", TIMEOUT_MODES)):
            if getattr(self, name) not in modes:
                raise ParamError(f"{_GP_PREFIX}.{name} must be one of {', '.join(map(repr, modes))}, "
                                 f"got {getattr(self, name)!r}")
        if abs(self.macro_size - 2.0 * self.micro_size) > 1e-9 * self.macro_size:
            raise ParamError(
                f"{_GP_PREFIX}.macro_size must be twice micro_size (a macro region splits into 2 x 2 micro "
                f"regions), got {self.macro_size} and {self.micro_size}")
        # Bernoulli variance lies in [0, 0.25]; a threshold above 0.25 would split every region
        # before any observation.
        if not (_gp_finite(self.split_threshold) and 0.0 < self.split_threshold <= 0.25):
            raise ParamError(f"{_GP_PREFIX}.split_threshold must be in (0, 0.25], got {self.split_threshold!r}")
        if not (_gp_finite(self.gp_prior_mean) and 0.0 <= self.gp_prior_mean <= 1.0):
            raise ParamError(f"{_GP_PREFIX}.gp_prior_mean must be in [0, 1], got {self.gp_prior_mean!r}")
        if self.gp_jitter > 1e-3 * self.gp_signal_variance:
            raise ParamError(f"{_GP_PREFIX}.gp_jitter must be at most 1e-3 * gp_signal_variance, got {self.gp_jitter!r}")
        for name, low in (("grasp_starts", 1), ("grasp_rcl_size", 1), ("ils_max_iterations", 0),
                          ("ils_patience", 1), ("perturb_max", 1), ("seed", 0)):
            integer_at_least(f"{_GP_PREFIX}.{name}", getattr(self, name), low)


def _gp_finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _gp_positive(name: str, value: Any) -> None:
    if not (_gp_finite(value) and value > 0):
        raise ParamError(f"{_GP_PREFIX}.{name} must be a positive finite number, got {value!r}")


def _gp_non_negative(name: str, value: Any) -> None:
    if not (_gp_finite(value) and value >= 0):
        raise ParamError(f"{_GP_PREFIX}.{name} must be a non-negative finite number, got {value!r}")
