"""Google OR-Tools routing for With Prior's open-path orienteering problem (the paper's "standard solver").

:func:`solve_prior_op_info`: one vehicle from a start node to a dummy end node whose arcs cost 0
(open path), a distance dimension of capacity D_rem, every region a disjunction (optional) with
drop penalty = reward (scaled so that one unit of reward outweighs 1000 m of travel: the objective
is the OP's reward, travel only breaks ties), guided local search (GLS), started from a given route
(the ILS's, :mod:`.route`).  Distances are integers in millimetres, rounded up, so the integer route
length bounds the true one.

With a solution limit (counted work) the GLS stops after that many solutions and OR-Tools reads its
arc costs from a C++ matrix (``RegisterTransitMatrix``): the same integers as the Python callback,
hence the same search (a test checks), 3.5-5 times faster per solution on 50 m maps.  Without one
(wall-clock mode) the clock ends the search, with a Python arc callback and OR-Tools' default
100 ms per LNS neighbour.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

DIST_SCALE = 1000.0          # OR-Tools integer distances: millimetres
REWARD_SCALE = 1.0e6         # drop penalty per unit of reward (= 1000 m of travel)


@dataclass(frozen=True)
class OrToolsResult:
    """:func:`solve_prior_op_info`'s answer: the route (indices), and how the search ended."""

    route: np.ndarray
    ok: bool
    solutions: int          # solutions of the search (OR-Tools' own count)
    wall_s: float
    clock_bound: bool       # stopped by the wall clock rather than the solution limit


def solve_prior_op(start: np.ndarray, points: np.ndarray, rewards: np.ndarray, budget: float,
                   time_limit_s: float, dist: np.ndarray | None = None,
                   initial: np.ndarray | None = None,
                   solution_limit: int | None = None) -> tuple[np.ndarray, bool]:
    """Open-path OP with OR-Tools routing (module docstring): (route as indices, solved?).

    See :func:`solve_prior_op_info`, which also says how the search ended.
    """
    res = solve_prior_op_info(start, points, rewards, budget, time_limit_s, dist, initial, solution_limit)
    return res.route, res.ok


def solve_prior_op_info(start: np.ndarray, points: np.ndarray, rewards: np.ndarray, budget: float,
                        time_limit_s: float, dist: np.ndarray | None = None,
                        initial: np.ndarray | None = None,
                        solution_limit: int | None = None, trace: list | None = None, *,
                        matrix: bool | None = None) -> OrToolsResult:
    """Open-path OP with OR-Tools routing (module docstring).

    ``points`` (N x 2), ``rewards`` (N,) > 0, ``budget`` = D_rem [m].  Nodes farther than the
    budget from the start must have been removed by the caller (they are dropped anyway).
    ``initial``: a feasible route (indices) to start the guided local search from instead of
    the cheapest-insertion construction.

    ``solution_limit``: stop after that many solutions of the search (OR-Tools'
    ``RoutingSearchParameters.solution_limit``) rather than at ``time_limit_s``.  The search is
    then deterministic: the same route on any machine and under any load.  ``time_limit_s``
    (also given to each LNS neighbour's completion search, ``lns_time_limit``, 100 ms by
    default) is then only a safety net, to be chosen so that it never binds; the arc costs come
    from a C++ matrix (the same integers as the Python callback, so the same search, faster).
    Without it (wall-clock mode, the code before issue 23, unchanged) the wall-clock
    ``time_limit_s`` ends the search.

    ``trace``: a list to append ``(solution number, wall s, objective, reward)`` to at every
    solution that improves the objective (observation only: the search is the same).  With a
    solution limit N the answer is the last of them numbered <= N, so one traced search shows
    the route of every smaller limit (``benchmarks/bench_with_prior_route.py``).  ``matrix``: arc
    costs from the C++ matrix (True) or the Python callback (False); default: the matrix exactly
    when there is a solution limit.
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    t0 = time.perf_counter()
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    n = points.shape[0]
    if n == 0:
        return OrToolsResult(np.zeros(0, dtype=np.int64), True, 0, 0.0, False)
    if solution_limit is not None and (isinstance(solution_limit, bool) or int(solution_limit) != solution_limit
                                       or solution_limit < 1):
        raise ValueError(f"solution_limit must be an integer >= 1, got {solution_limit!r}")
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

    if not (solution_limit is not None if matrix is None else matrix):
        def arc(i, j):
            return rows[manager.IndexToNode(i)][manager.IndexToNode(j)]

        cb = routing.RegisterTransitCallback(arc)
    else:
        cb = routing.RegisterTransitMatrix(rows)
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    cap = int(math.floor(budget * DIST_SCALE))
    routing.AddDimension(cb, 0, cap, True, "distance")
    for k in range(n):
        penalty = max(1, int(round(float(rewards[k]) * REWARD_SCALE)))
        routing.AddDisjunction([manager.NodeToIndex(k + 1)], penalty)
    sp = pywrapcp.DefaultRoutingSearchParameters()
    sp.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION
    sp.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    limit_ms = max(1, int(round(time_limit_s * 1000.0)))
    sp.time_limit.FromMilliseconds(limit_ms)
    if solution_limit is not None:
        sp.solution_limit = int(solution_limit)
        sp.lns_time_limit.CopyFrom(sp.time_limit)
    if trace is not None:
        best = [math.inf]
        t_cb = time.perf_counter()

        def on_solution():
            cost = routing.CostVar().Value()
            if cost < best[0]:
                best[0] = cost
                idx, got = routing.NextVar(routing.Start(0)).Value(), 0.0
                while not routing.IsEnd(idx):
                    node = manager.IndexToNode(idx)
                    got += float(rewards[node - 1]) if 1 <= node <= n else 0.0
                    idx = routing.NextVar(idx).Value()
                trace.append((int(routing.solver().Solutions()), time.perf_counter() - t_cb, int(cost), got))

        routing.AddAtSolutionCallback(on_solution)
    sol = None
    t_search = time.perf_counter()
    if initial is not None and len(initial):
        routing.CloseModelWithParameters(sp)
        start_sol = routing.ReadAssignmentFromRoutes([[int(k) + 1 for k in initial]], True)
        if start_sol is not None:
            t_search = time.perf_counter()
            sol = routing.SolveFromAssignmentWithParameters(start_sol, sp)
    if sol is None:
        t_search = time.perf_counter()
        sol = routing.SolveWithParameters(sp)
    searched = time.perf_counter() - t_search
    solutions = int(routing.solver().Solutions())
    # The GLS never ends by itself: short of the solution limit, the clock stopped it (a tiny
    # instance without any move is the exception, hence the elapsed-time condition).
    bound = solution_limit is None or (solutions < solution_limit and searched >= 0.99 * limit_ms / 1000.0)
    wall = time.perf_counter() - t0
    if sol is None:
        return OrToolsResult(np.zeros(0, dtype=np.int64), False, solutions, wall, bound)
    route = []
    idx = routing.Start(0)
    while not routing.IsEnd(idx):
        node = manager.IndexToNode(idx)
        if 1 <= node <= n:
            route.append(node - 1)
        idx = sol.Value(routing.NextVar(idx))
    return OrToolsResult(np.asarray(route, dtype=np.int64), True, solutions, wall, bound)
