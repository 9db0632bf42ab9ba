"""With Prior: the upper-bound baseline of HIMoS Sec. VI (knows the true substrate density).

**Offline route.**  The map is tiled by the global planner's micro regions (2 m, Tab. I): the
:class:`MultiResolutionGraph` with every macro region split.  Each node's reward is Eq. (5) with
the *true* hard-substrate fraction of its region in place of the GP mean and zero sigma
(``calc_info_reward(rho_true, 0, area, ...)`` = rho_true x lambda^area), so it is on the same
scale as HIMoS's rewards.  One budgeted orienteering problem is solved from the start position
under D_rem = T_total / c (c from ``global_planner.c``): an open path through the nodes with
reward > 0 within D_rem of the start, maximising the collected reward, Euclidean length
<= D_rem.

**Solver** (:func:`plan_prior_route`), within the compute limit ``with_prior.time_limit_s``
(the paper: a generous 100 s):

1. the project's ILS (:func:`solve_op`, GRASP + ILS) with deterministic effort limits far above
   the online planner's (``with_prior.ils_*``: 4 GRASP starts, <= 10 000 rounds, patience
   2000, 10^10 matrix entries; capped at ``ils_share`` = half of the limit);
2. Google OR-Tools routing (:func:`solve_prior_op`), the "standard solver" of the paper, started
   from the ILS route: one vehicle from a start node to a dummy end node whose arcs cost 0 (open
   path), a distance dimension of capacity D_rem, every region a disjunction (optional) with
   drop penalty = reward (scaled so that one unit of reward outweighs 1000 m of travel: the
   objective is the OP's reward, travel only breaks ties), guided local search for the rest of
   the limit.  Distances are integers in millimetres, rounded up, so the integer route length
   bounds the true one.

The better route (in reward) is flown.  Why both: alone, OR-Tools (cheapest-insertion start,
GLS, 10 s) reached 89.6 on hard_01 where the ILS reaches 96.9 (other first-solution strategies:
70-88); started from the ILS route it never loses and improved it on hard_02 (79.4 -> 83.0).
A solve bound by the wall-clock limit (the GLS, and the ILS if its cap binds) may differ between
machines; the ILS part repeats exactly.

**Execution.**  The same receding-horizon Local Planner as HIMoS (same parameters, same
directives), through :class:`HimosPlanner` with :meth:`make_global` returning a
:class:`RouteFollower` (in-process in batch runs and behind the local planner node alike): it walks the fixed route in order - v_next = the next route node,
T_local = max(c ||e_next||, t_local_min) capped at T_rem as in Alg. 1 - and reports
``exhausted`` when the route is done (the local planner then continues on information only).
HasReached is the global planner's (reach radius 1 m for a micro region); a node whose
T_local runs out is skipped (HimosPlanner marks it visited), never revisited.  The offline
solve time is the one entry of ``timings.global_solve_s``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from himos_core.params import Params
from himos_core.planner_api import Directive, MissionContext, PlanStats, has_reached, reach_radius, t_local_of
from himos_core.world.grid import SeabedWorld
from himos_planning.global_planner import MultiResolutionGraph, solve_op
from himos_planning.global_planner.node_stats import aggregate_node_stats
from himos_planning.global_planner.op_solver import path_length
from himos_planning.global_planner.reward import calc_info_reward
from himos_planning.hierarchy import HimosPlanner

DIST_SCALE = 1000.0          # OR-Tools integer distances: millimetres
REWARD_SCALE = 1.0e6         # drop penalty per unit of reward (= 1000 m of travel)


@dataclass(frozen=True)
class PriorRoute:
    """The offline route: node ids of the micro graph, in visiting order, and its statistics."""

    ids: np.ndarray
    points: np.ndarray
    reward: float
    length: float
    d_rem: float
    n_nodes: int            # nodes with reward > 0 within D_rem of the start (the OP instance)
    solve_s: float           # rewards + OR-Tools solve (the offline compute)
    solver: str             # 'ortools' | 'ils'
    ils_reward: float       # reward of the ILS route (OR-Tools' starting point)
    ortools_reward: float   # reward of OR-Tools' final route (-1 if none / infeasible)


def solve_prior_op(start: np.ndarray, points: np.ndarray, rewards: np.ndarray, budget: float,
                   time_limit_s: float, dist: np.ndarray | None = None,
                   initial: np.ndarray | None = None,
                   solution_limit: int | None = None) -> tuple[np.ndarray, bool]:
    """Open-path OP with OR-Tools routing (module docstring): (route as indices, solved?).

    ``points`` (N x 2), ``rewards`` (N,) > 0, ``budget`` = D_rem [m].  Nodes farther than the
    budget from the start must have been removed by the caller (they are dropped anyway).
    ``initial``: a feasible route (indices) to start the guided local search from instead of
    the cheapest-insertion construction.

    ``solution_limit``: stop after that many solutions of the search (OR-Tools'
    ``RoutingSearchParameters.solution_limit``) rather than at ``time_limit_s``.  The search is
    then deterministic: the same route on any machine and under any load.  ``time_limit_s``
    (also given to each LNS neighbour's completion search, ``lns_time_limit``, 100 ms by
    default) is then only a safety net, to be chosen so that it never binds.  Without it (the
    default, as in :func:`plan_prior_route`) the wall-clock ``time_limit_s`` ends the search.
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    points = np.asarray(points, dtype=float).reshape(-1, 2)
    n = points.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64), True
    start = np.asarray(start, dtype=float).reshape(2)
    if dist is None:
        dist = np.hypot(points[:, None, 0] - points[None, :, 0], points[:, None, 1] - points[None, :, 1])
    sd = np.hypot(points[:, 0] - start[0], points[:, 1] - start[1])
    # OR-Tools nodes: 0 = start, 1..n = regions, n + 1 = dummy end (all arcs into it cost 0)
    m = np.zeros((n + 2, n + 2), dtype=np.int64)
    m[1:n + 1, 1:n + 1] = np.ceil(dist * DIST_SCALE)
    m[0, 1:n + 1] = np.ceil(sd * DIST_SCALE)
    m[1:n + 1, 0] = m[0, 1:n + 1]
    m[:, n + 1] = 0
    m[n + 1, :] = 0
    rows = m.tolist()
    manager = pywrapcp.RoutingIndexManager(n + 2, 1, [0], [n + 1])
    routing = pywrapcp.RoutingModel(manager)

    def arc(i, j):
        return rows[manager.IndexToNode(i)][manager.IndexToNode(j)]

    cb = routing.RegisterTransitCallback(arc)
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    cap = int(math.floor(budget * DIST_SCALE))
    routing.AddDimension(cb, 0, cap, True, "distance")
    for k in range(n):
        penalty = max(1, int(round(float(rewards[k]) * REWARD_SCALE)))
        routing.AddDisjunction([manager.NodeToIndex(k + 1)], penalty)
    sp = pywrapcp.DefaultRoutingSearchParameters()
    sp.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION
    sp.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    sp.time_limit.FromMilliseconds(max(1, int(round(time_limit_s * 1000.0))))
    if solution_limit is not None:
        if solution_limit < 1:
            raise ValueError(f"solution_limit must be >= 1, got {solution_limit}")
        sp.solution_limit = int(solution_limit)
        sp.lns_time_limit.CopyFrom(sp.time_limit)
    sol = None
    if initial is not None and len(initial):
        routing.CloseModelWithParameters(sp)
        start_sol = routing.ReadAssignmentFromRoutes([[int(k) + 1 for k in initial]], True)
        if start_sol is not None:
            sol = routing.SolveFromAssignmentWithParameters(start_sol, sp)
    if sol is None:
        sol = routing.SolveWithParameters(sp)
    if sol is None:
        return np.zeros(0, dtype=np.int64), False
    route = []
    idx = routing.Start(0)
    while not routing.IsEnd(idx):
        node = manager.IndexToNode(idx)
        if 1 <= node <= n:
            route.append(node - 1)
        idx = sol.Value(routing.NextVar(idx))
    return np.asarray(route, dtype=np.int64), True


def prior_graph(ctx_grid, params: Params) -> MultiResolutionGraph:
    """The global planner's graph with every macro region split: V_opt = the 2 m micro regions."""
    gp = params.global_planner
    g = MultiResolutionGraph(ctx_grid, gp.macro_size, gp.micro_size, gp.split_threshold)
    g.force_split(np.arange(g.n_macro))
    return g


def prior_rewards(graph: MultiResolutionGraph, truth: SeabedWorld, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """(micro ids, Eq. 5 rewards with the true density rho and sigma = 0)."""
    gp = params.global_planner
    ids = graph.micro_ids()
    rho = aggregate_node_stats(graph, truth.substrate.ravel().astype(np.float64),
                               np.zeros(graph.grid.size), ids).rho
    r = calc_info_reward(rho, np.zeros_like(rho), graph.area[ids], np.zeros(ids.size, dtype=bool),
                         gp.beta, gp.micro_size)
    return ids, r


def plan_prior_route(graph: MultiResolutionGraph, truth: SeabedWorld, params: Params, start: np.ndarray,
                     budget: float, time_limit_s: float | None = None) -> PriorRoute:
    """The offline route from ``start`` for a mission of ``budget`` seconds (module docstring).

    The compute limit ``time_limit_s`` (default ``with_prior.time_limit_s``) is shared: the ILS
    may use up to ``ils_share`` of it (its deterministic effort limits usually stop it first),
    OR-Tools' guided local search, started from the ILS route, the rest.
    """
    wp = params.with_prior
    limit = wp.time_limit_s if time_limit_s is None else float(time_limit_s)
    t0 = time.perf_counter()
    gp = params.global_planner
    ids, r = prior_rewards(graph, truth, params)
    d_rem = budget / gp.c
    xy = np.asarray(start, dtype=float)[:2]
    pts = graph.centre[ids]
    sd = np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])
    cand = np.flatnonzero((r > 0) & (sd <= d_rem))
    dist = graph.distances(ids[cand], ids[cand])
    ils = solve_op(xy, pts[cand], r[cand], d_rem, np.random.default_rng(gp.seed), dist=dist,
                   start_dist=sd[cand], max_iterations=wp.ils_max_iterations, patience=wp.ils_patience,
                   grasp_starts=wp.ils_grasp_starts, rcl_size=gp.grasp_rcl_size, perturb_max=gp.perturb_max,
                   work_budget=wp.ils_work_budget * 1e6, time_cap=wp.ils_share * limit)
    rest = max(limit - (time.perf_counter() - t0), 0.05 * limit)
    route, ok = solve_prior_op(xy, pts[cand], r[cand], d_rem, rest, dist=dist, initial=ils.route)
    solve_s = time.perf_counter() - t0
    solver = "ortools"
    feasible = ok and path_length(xy, pts[cand], route) <= d_rem + 1e-6
    rew = float(r[cand][route].sum()) if feasible else -1.0
    if rew < ils.reward - 1e-9:
        route, solver = ils.route, "ils"
    sel = cand[route]
    return PriorRoute(ids=ids[sel], points=pts[sel], reward=float(r[sel].sum()),
                      length=path_length(xy, pts[cand], route), d_rem=float(d_rem), n_nodes=int(cand.size),
                      solve_s=solve_s, solver=solver, ils_reward=float(ils.reward), ortools_reward=rew)


class RouteFollower:
    """GlobalPlanner's interface (plan / has_reached / mark_visited) over a fixed route."""

    def __init__(self, graph: MultiResolutionGraph, route: PriorRoute, params: Params):
        self.graph = graph
        self.route = route
        self.params = params.global_planner
        self.i = 0                                # index of v_next in the route
        self.marked: list[int] = []               # node ids, in the order they were left

    def reach_radius(self, half_size: float) -> float:
        return reach_radius(self.params, half_size)

    def plan(self, pose: np.ndarray, belief, t_remaining: float) -> Directive:
        xy = np.asarray(pose, dtype=float)[:2]
        p = self.params
        if self.i >= len(self.route.ids):
            return Directive.none_left(xy, PlanStats.unsolved(t_remaining / p.c))
        v = int(self.route.ids[self.i])
        centre = self.graph.centre[v]
        e = float(np.hypot(*(centre - xy)))
        rest = self.route.ids[self.i + 1:]
        return Directive.to_region(p, centre, v, "micro", float(self.graph.half_size[v]),
                                   t_local_of(p, e, t_remaining), self.graph.centre[rest], rest,
                                   PlanStats.unsolved(t_remaining / p.c))

    def has_reached(self, pose: np.ndarray, directive: Directive) -> bool:
        return has_reached(pose, directive)

    def mark_visited(self, node_id: int, position=None) -> None:
        """Leave v_next if ``node_id`` is it; idempotent (HimosPlanner passes every visit each call)."""
        if self.i < len(self.route.ids) and int(node_id) == int(self.route.ids[self.i]):
            self.marked.append(int(node_id))
            self.i += 1


class WithPriorPlanner(HimosPlanner):
    """HIMoS's hierarchy with the global planner replaced by one offline route on the truth."""

    name = "with_prior"
    needs_ground_truth = True

    def __init__(self, time_limit_s: float | None = None) -> None:
        super().__init__()
        self._time_limit = time_limit_s
        self.prior: PriorRoute | None = None

    def make_global(self, ctx: MissionContext) -> RouteFollower:
        if ctx.truth is None:
            raise ValueError("With Prior needs the ground truth (needs_ground_truth = True)")
        graph = prior_graph(ctx.grid, ctx.params)
        self.prior = plan_prior_route(graph, ctx.truth, ctx.params, ctx.start, ctx.budget, self._time_limit)
        return RouteFollower(graph, self.prior, ctx.params)

    @property
    def follower(self) -> RouteFollower:
        return self.backend.global_planner

    def reset(self, ctx: MissionContext) -> None:
        super().reset(ctx)
        self.timings.global_solve_s.append(self.prior.solve_s)
        self.reached: list[tuple[float, int, bool]] = []   # (t, node id, reached (False: T_local ran out))

    def _needs_global(self, t: float, pose: np.ndarray) -> bool:
        d, timeouts = self.directive, self.local_timeouts
        need = super()._needs_global(t, pose)
        if need and d is not None and not d.exhausted and d.v_next_id >= 0 and t < self.t_next_global:
            self.reached.append((t, int(d.v_next_id), self.local_timeouts == timeouts))
        return need

    def _ask_global(self, t: float, pose: np.ndarray, belief) -> None:
        n = len(self.timings.global_solve_s)
        super()._ask_global(t, pose, belief)
        del self.timings.global_solve_s[n:]     # walking the fixed route is not a solve
