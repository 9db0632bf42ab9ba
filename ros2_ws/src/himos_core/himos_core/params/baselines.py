"""The parameter file's sections for the baselines of HIMoS Sec. VI: MCTS and With Prior.

(Boustrophedon has no parameters beyond the vehicle's and the sensors'.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from himos_core.params.checks import ParamError, integer_at_least, positive


#: planner registry name of each MCTS setting -> the MctsParams field with its simulations per decision
MCTS_SIMS_FIELD = {"mcts": "sims", "mcts_cheap": "sims_cheap", "mcts_deep": "sims_deep"}


@dataclass(frozen=True)
class MctsParams:
    """The MCTS baseline (Sec. VI, Tab. I action space): UCT over simulated sensing futures.

    ``sims`` simulations per decision (the paper-faithful default: what 0.5 s buys on the
    reference machine; 0 = stop on the wall clock after ``time_budget_s`` instead), ``sims_cheap``
    for large sweeps, ``sims_deep`` for the check whether more search removes the plateau;
    ``depth`` steps per simulation (tree + rollout), ``discount`` per step, ``c_uct`` the UCB1
    constant on min-max normalised values, ``info_weight`` the weight of the FLC information gain
    [targets per nat] and ``fls_weight`` that of the FLS gain relative to the FLC one;
    ``rollout_forward`` the probability that the rollout policy surges straight on;
    ``heading_bins`` the heading quantisation of the precomputed FOV tables; ``batch`` the
    simulations that descend the tree together (virtual loss) and are simulated as one numpy
    batch (1 = plain sequential UCT).
    """

    sims: int = 600
    sims_cheap: int = 120
    sims_deep: int = 2400
    time_budget_s: float = 0.5
    depth: int = 12
    discount: float = 0.95
    c_uct: float = 1.0
    info_weight: float = 0.1
    fls_weight: float = 0.1
    rollout_forward: float = 0.5
    heading_bins: int = 72
    batch: int = 1

    def check(self) -> None:
        for name, low in (("sims", 0), ("sims_cheap", 1), ("sims_deep", 1), ("depth", 1),
                          ("heading_bins", 8), ("batch", 1)):
            integer_at_least(f"mcts.{name}", getattr(self, name), low)
        for name in ("time_budget_s", "c_uct"):
            positive(f"mcts.{name}", getattr(self, name))
        for name in ("info_weight", "fls_weight"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ParamError(f"mcts.{name} must be a non-negative number, got {v!r}")
        if not 0.0 < self.discount <= 1.0:
            raise ParamError(f"mcts.discount must be in (0, 1], got {self.discount}")
        for name in ("rollout_forward",):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                raise ParamError(f"mcts.{name} must be in [0, 1], got {v!r}")


@dataclass(frozen=True)
class WithPriorParams:
    """The With Prior upper bound (Sec. VI): one offline orienteering route on the true density.

    The project's ILS (GRASP starts ``ils_grasp_starts``, at most ``ils_max_iterations`` rounds,
    ``ils_patience`` rounds without improvement, ``ils_work_budget`` million cost-matrix
    entries - deterministic effort limits, far above the online planner's), then OR-Tools'
    guided local search from its route, for ``ortools_solution_limit`` solutions (counted work:
    the route repeats on any machine and can be cached); ``safety_limit_s`` is then the
    wall-clock safety net of the whole solve, never meant to bind.  With
    ``ortools_solution_limit`` 0 (the paper's literal rule) ``time_limit_s`` (the paper: a
    generous 100 s) is the compute limit instead: the ILS may use up to ``ils_share`` of it,
    the GLS the rest.

    ``route_c`` (issue 35) is the route's own time-allocation factor: the route is solved under
    D = T_total / route_c and each directive gets T_local = route_c ||e_next||.  The paper gives
    With Prior no value; ``with_prior_paper`` flies the literal reading, route_c = c.
    ``resolve_ahead_s`` > 0 re-solves the route on the true prior from the current pose, with the
    time left and without the regions already left, when the route is exhausted or the vehicle
    is more than that many seconds ahead of the route's schedule (0: never, the paper).
    """

    time_limit_s: float = 100.0
    ils_share: float = 0.5
    ils_grasp_starts: int = 4
    ils_max_iterations: int = 10000
    ils_patience: int = 2000
    ils_work_budget: float = 10000.0
    ortools_solution_limit: int = 0
    safety_limit_s: float = 1000.0
    route_c: float = 6.0
    resolve_ahead_s: float = 0.0

    def check(self) -> None:
        positive("with_prior.time_limit_s", self.time_limit_s)
        positive("with_prior.route_c", self.route_c)
        if not (math.isfinite(self.resolve_ahead_s) and self.resolve_ahead_s >= 0.0):
            raise ParamError(f"with_prior.resolve_ahead_s must be a number of seconds >= 0, got {self.resolve_ahead_s}")
        positive("with_prior.safety_limit_s", self.safety_limit_s)
        positive("with_prior.ils_work_budget", self.ils_work_budget)
        if not 0.0 < self.ils_share < 1.0:
            raise ParamError(f"with_prior.ils_share must be in (0, 1), got {self.ils_share}")
        for name, low in (("ils_grasp_starts", 1), ("ils_max_iterations", 0), ("ils_patience", 1),
                          ("ortools_solution_limit", 0)):
            integer_at_least(f"with_prior.{name}", getattr(self, name), low)
