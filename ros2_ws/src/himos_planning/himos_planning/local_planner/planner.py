"""The receding-horizon local planner (HIMoS Sec. V): one plan per cycle, N_exec steps executed.

:meth:`LocalPlanner.plan` snapshots the belief, builds the information objective over the
reachable active map, warm-starts IPOPT from the best in J of three feasible candidates - the
shifted previous plan, a straight line towards v_next, and a greedy tour over the nearby
sampling candidates - and returns the best of {optimised, candidates} in J, so the executed
plan is never worse than the candidates it started from.  IPOPT failures, wall-time
caps and non-finite results fall back to the best feasible candidate and are counted.  Every
returned control is inside the limits of Tab. I.

In real time (realtime.py) a plan can be given a ``deadline``: IPOPT stops there, and
when less than ``MIN_SOLVE_S`` is left it is not started, so the best warm start is executed.
Such a plan is marked ``degraded``.  Without a deadline (batch, lockstep) nothing changes.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from himos_core.params import Params
from himos_core.world.grid import GridSpec
from himos_planning.belief import Belief
from himos_planning.local_planner import kernels
from himos_planning.local_planner.belief_dynamics import snapshot
from himos_planning.local_planner.nlp import LocalNlp, NlpSolution
from himos_planning.local_planner.objective import InfoObjective
from himos_planning.local_planner.warm_starts import candidate_tour, clip_plan, rollout, straight_line

# Below this much time before the deadline IPOPT is not started (one iteration costs ~10-50 ms).
MIN_SOLVE_S = 0.05
SOLVED, FALLBACK_SHIFTED, FALLBACK_STRAIGHT, ACCEPTABLE, FALLBACK_TOUR = 0, 1, 2, 3, 4  # = himos_msgs/LocalPlan STATUS_*


# One cache per thread: an NLP holds its solve's state (the objective its callbacks read, IPOPT's
# work memory), so two planners solving at once in one process - the vehicles of a composed fleet
# graph over a link, which plan a step concurrently - must not share one (they crashed CasADi).
_NLP_CACHE = threading.local()


@dataclass
class LocalPlan:
    """One cycle's result: the plan to execute and how it was obtained."""

    u: np.ndarray             # (H, 3) controls, inside the limits
    x: np.ndarray             # (H+1, 3) predicted states
    status: int               # SOLVED / ACCEPTABLE / FALLBACK_*
    solver_status: str        # IPOPT's return status
    solve_time: float         # wall time of the whole cycle [s]
    iterations: int
    cost: float               # J of the chosen plan
    candidate_costs: dict     # J of every candidate considered
    horizon: int
    work: int = 0             # pair evaluations of the solve (the anytime cut's unit, nlp.py)
    degraded: bool = False    # real time: cut by its deadline, or IPOPT skipped for the best warm start


@dataclass
class LocalStats:
    solves: int = 0
    failures: int = 0             # IPOPT did not succeed (incl. the work cut and the wall-time net)
    fallbacks: int = 0            # a candidate other than the optimised plan was executed
    solve_times: list = field(default_factory=list)
    iterations: list = field(default_factory=list)


class LocalPlanner:
    """Sec. V for one vehicle on one grid; keeps the previous plan for warm starts."""

    def __init__(self, grid: GridSpec, params: Params):
        self.grid = grid
        self.params = params
        self._prev: LocalPlan | None = None
        self.stats = LocalStats()
        # When a list, every cycle's problem is appended (snapshot, pose, parameters, warm starts)
        # so that solver settings can be compared offline on real planning problems.
        self.recorded: list | None = None
        self.last_snapshot = None
        kernels.warm_up()        # the compiled objective, once per process (not in the first cycle)

    def nlp(self, horizon: int, n_others: int = 0) -> LocalNlp:
        """The NLP for a horizon length, built on first use and cached (one per shape).

        The cache is per thread (of a process), keyed by everything the NLP is built from
        (horizon, local planner and vehicle parameters, map extent): building one costs ~0.15 s
        and a mission with H in [8, 60] uses ~40 shapes, so a batch worker flying many missions
        builds them once.  A solve keeps no state between calls (nlp.py), so reuse does not
        change results; but one NLP solves one problem at a time, hence a cache per thread.
        """
        cache = getattr(_NLP_CACHE, "by_key", None)
        if cache is None:
            cache = _NLP_CACHE.by_key = {}
        key = (horizon, self.params.local_planner, self.params.vehicle, tuple(self.grid.extent), int(n_others))
        if key not in cache:
            cache[key] = LocalNlp(horizon, self.params, self.grid.extent, n_others=n_others)
        return cache[key]

    def horizon_for(self, t_local_remaining: float) -> int:
        """H = floor(T_local / dt), clamped to [h_min, h_max] (parameter file)."""
        lp = self.params.local_planner
        h = int(math.floor(max(t_local_remaining, 0.0) / self.params.vehicle.dt + 1e-9))
        return min(max(h, lp.h_min), lp.h_max)

    def terminal_step(self, t_local_remaining: float, horizon: int) -> int:
        """k_T = min(H, floor(T_local,remaining / dt)), at least 1: the step at which T_local runs
        out, where the terminal cost pulls towards v_next (nlp.py)."""
        k = int(math.floor(max(t_local_remaining, 0.0) / self.params.vehicle.dt + 1e-9))
        return min(max(k, 1), horizon)

    def reset(self) -> None:
        self._prev = None

    def _shifted(self, x0: np.ndarray, horizon: int, fill: np.ndarray) -> np.ndarray | None:
        """The previous plan without its executed steps, padded with ``fill`` to ``horizon``."""
        if self._prev is None:
            return None
        rest = self._prev.u[self.params.local_planner.n_exec:]
        if len(rest) >= horizon:
            return rest[:horizon].copy()
        return np.vstack([rest, fill[len(rest):horizon]])

    def plan(self, pose: np.ndarray, belief: Belief, v_next: np.ndarray | None, t_local_remaining: float,
             u_prev: np.ndarray | None = None, deadline: float | None = None,
             others=None, margin=None) -> LocalPlan:
        """Plan from ``pose`` towards ``v_next`` (None: information only) within the local budget;
        ``deadline``: monotonic time by which the plan is needed (real time only, module docstring).
        ``others(H) -> (n, H, 2)``: a fleet's other vehicles' predicted positions at steps 1..H; the
        plan then keeps ``fleet.d_sep`` from them (a constraint of the NLP, and a candidate that
        comes closer than the vehicles already are is not executed while another keeps clear).
        ``margin(H) -> (n, H)``: metres added to ``d_sep`` per other vehicle and step, where its
        position is known only roughly (a fleet over a slow link: runner/fleet_link.py)."""
        t_start = time.perf_counter()
        params, lp, veh = self.params, self.params.local_planner, self.params.vehicle
        x0 = np.asarray(pose, dtype=float)
        if x0.shape != (3,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"local planner: pose must be 3 finite numbers, got {pose!r}")
        H = self.horizon_for(t_local_remaining)
        q = None if others is None else np.asarray(others(H), dtype=float).reshape(-1, H, 2)
        if q is not None and q.shape[0] == 0:
            q = None
        nlp = self.nlp(H, 0 if q is None else q.shape[0])
        sep_lower = None
        if q is not None:
            # d_sep^2, or the squared distance now where the vehicles are already closer (never closer still)
            now = np.sum((q - x0[None, None, :2]) ** 2, axis=2)
            m = np.zeros(q.shape[:2]) if margin is None else np.asarray(margin(H), dtype=float).reshape(q.shape[:2])
            sep_lower = np.minimum((params.fleet.d_sep + m) ** 2, now[:, :1] * 0.999).reshape(-1)
        reach = veh.v_max * H * veh.dt + params.sensors.fls.range + lp.cull_sigmas / lp.gamma_d \
            + self.grid.resolution * lp.pool_factor
        snap = snapshot(belief, lp.delta, lp.pool_factor, centre=x0, radius=reach)
        self.last_snapshot = snap
        objective = InfoObjective(snap, x0, H, params)
        u_prev = np.zeros(3) if u_prev is None else np.asarray(u_prev, dtype=float)
        p = nlp.parameters(x_init=x0, v_next=v_next, u_prev=u_prev,
                           k_terminal=self.terminal_step(t_local_remaining, H), others=q)

        straight = straight_line(x0, v_next, H, veh.v_max, veh.omega_max, veh.dt)
        candidates = {"straight": straight}
        shifted = self._shifted(x0, H, straight)
        if shifted is not None:
            candidates["shifted"] = clip_plan(shifted, veh.v_max, veh.omega_max)
        tour = candidate_tour(x0, snap.cand_xy, v_next, H, veh.v_max, veh.omega_max, veh.dt,
                              params.sensors.dlc.side / 2.0)
        if tour is not None:
            candidates["tour"] = tour
        if q is not None:             # a fleet: holding still is always a candidate
            candidates["hold"] = np.zeros((H, 3))

        def gap(u: np.ndarray) -> float:
            """The least margin of a plan to the separation bound (>= 0: it keeps clear)."""
            x = rollout(x0, u, veh.dt)
            return float(np.min(np.sum((x[None, 1:, :2] - q) ** 2, axis=2).reshape(-1) - sep_lower))
        def cost(u: np.ndarray) -> float:
            x = rollout(x0, u, veh.dt)
            if q is not None and gap(u) < -1e-9:      # a fleet: too close to another vehicle loses
                return math.inf
            j = nlp.total_cost(objective, x, u, p)
            return j if math.isfinite(j) else math.inf  # a poisoned belief must not win a comparison

        costs = {name: cost(u) for name, u in candidates.items()}
        start_name = min(costs, key=costs.get)
        u_guess = candidates[start_name]
        if self.recorded is not None:
            self.recorded.append({"snapshot": snap, "x0": x0, "horizon": H, "p": p.copy(),
                                  "candidates": {k: v.copy() for k, v in candidates.items()}})
        skip = deadline is not None and deadline - time.monotonic() < MIN_SOLVE_S
        if skip:
            sol = NlpSolution(u=u_guess, x=rollout(x0, u_guess, veh.dt), status="skipped_for_deadline",
                              success=False, iterations=0, solve_time=0.0, deadline_hit=True)
        else:
            sol = nlp.solve(objective, p, rollout(x0, u_guess, veh.dt), u_guess,
                            deadline=math.inf if deadline is None else deadline, sep_lower=sep_lower)
        self.stats.solves += 1
        self.stats.iterations.append(sol.iterations)
        if not sol.success:
            self.stats.failures += 1
        if not skip and np.all(np.isfinite(sol.u)):
            u_opt = clip_plan(sol.u, veh.v_max, veh.omega_max)
            candidates["optimised"] = u_opt
            costs["optimised"] = cost(u_opt)
        # Ties go to the optimised plan if IPOPT succeeded, else to the straight line (so an
        # all-infinite comparison, i.e. a poisoned belief, executes the straight line).
        rank = {"optimised": 0 if sol.success else 4, "straight": 1, "shifted": 2, "tour": 3, "hold": 5}
        chosen = min(costs, key=lambda k: (costs[k], rank[k]))
        if q is not None and not math.isfinite(costs[chosen]):
            # every plan comes too close (or none is finite): the one that keeps farthest from the others
            chosen = max(candidates, key=lambda k: (gap(candidates[k]), -rank[k]))
        if chosen == "optimised":
            status = SOLVED if sol.status == "Solve_Succeeded" else ACCEPTABLE
        else:
            self.stats.fallbacks += 1
            status = {"straight": FALLBACK_STRAIGHT, "shifted": FALLBACK_SHIFTED, "tour": FALLBACK_TOUR,
                      "hold": FALLBACK_STRAIGHT}[chosen]
        u = candidates[chosen]
        result = LocalPlan(u=u, x=rollout(x0, u, veh.dt), status=status, solver_status=sol.status,
                           solve_time=time.perf_counter() - t_start, iterations=sol.iterations,
                           cost=costs[chosen], candidate_costs=costs, horizon=H, work=sol.work,
                           degraded=sol.deadline_hit)
        self.stats.solve_times.append(result.solve_time)
        self._prev = result
        return result
