"""With Prior's offline route: one orienteering problem on the true substrate density (HIMoS Sec. VI).

**Offline route.**  The map is tiled by the global planner's micro regions (2 m, Tab. I): the
:class:`MultiResolutionGraph` with every macro region split.  Each node's reward is Eq. (5) with
the *true* hard-substrate fraction of its region in place of the GP mean and zero sigma
(``calc_info_reward(rho_true, 0, area, ...)`` = rho_true x lambda^area), so it is on the same
scale as HIMoS's rewards.  One budgeted orienteering problem is solved from the start position
under D_rem = T_total / route_c (``with_prior.route_c``, issue 35; ``with_prior_paper`` takes
route_c = c, the paper's literal reading): an open path through the nodes with reward > 0
within D_rem of the start, maximising the collected reward, Euclidean length <= D_rem.

**Solver** (:func:`plan_prior_route`):

1. the project's ILS (:func:`solve_op`, GRASP + ILS) with deterministic effort limits far above
   the online planner's (``with_prior.ils_*``: 8 GRASP starts, <= 10 000 rounds, patience
   2000, 10^10 matrix entries);
2. Google OR-Tools routing (:func:`.ortools_op.solve_prior_op_info`), the "standard solver" of the paper, started
   from the ILS route: one vehicle from a start node to a dummy end node whose arcs cost 0 (open
   path), a distance dimension of capacity D_rem, every region a disjunction (optional) with
   drop penalty = reward (scaled so that one unit of reward outweighs 1000 m of travel: the
   objective is the OP's reward, travel only breaks ties), guided local search (GLS).  Distances
   are integers in millimetres, rounded up, so the integer route length bounds the true one.

The better route (in reward) is flown.  Why both: alone, OR-Tools (cheapest-insertion start,
GLS, 10 s) reached 89.6 on hard_01 where the ILS reaches 96.9 (other first-solution strategies:
70-88); started from the ILS route it never loses and improved it on hard_02 (79.4 -> 83.0).

**Counted work** (the default, ``with_prior.ortools_solution_limit`` > 0): the GLS stops after
that many solutions (OR-Tools' deterministic ``solution_limit``) and the ILS on its effort
limits, so the route is a function of its inputs: the same on any machine and under any load
(a test solves twice).  The wall clock (``with_prior.safety_limit_s``) is then only a safety net
for the whole solve - ILS and GLS, and each LNS neighbour's completion search of the GLS - chosen
so that it never binds; :attr:`PriorRoute.clock_bound` says if it did (the route may then differ
between machines, and one warning line is printed).  The paper's 100 s (``time_limit_s``) is not
the net: the counted solve that matches the 100 s route takes about as much CPU, so under load it
would bind.  How the solution limit was chosen, and what it costs against the 100 s route: the
parameter file and ``benchmarks/bench_with_prior_route.py``.  In this mode OR-Tools reads its
arc costs from a C++ matrix (``RegisterTransitMatrix``): the same integers as the Python
callback, hence the same search (a test checks), 3.5-5 times faster per solution on 50 m maps.

**Wall-clock mode** (``ortools_solution_limit: 0``, the paper's literal rule and the code
before issue 23, kept unchanged as the benchmark's reference): the ILS may use up to
``ils_share`` of ``time_limit_s`` (its effort limits usually stop it first), the GLS runs until
the rest of the limit is spent, with a Python arc callback and OR-Tools' default 100 ms per LNS
neighbour.  Such a route depends on the machine and its load; it is never cached.

A counted route is looked up in, and stored to, the route cache (:mod:`.cache`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from himos_core.params import Params
from himos_core.world.grid import SeabedWorld
from himos_planning.baselines.with_prior.cache import (STORED, digest, load, route_cache_dir, route_key_inputs,
                                                       store, warn)
from himos_planning.baselines.with_prior.ortools_op import solve_prior_op_info
from himos_planning.global_planner import MultiResolutionGraph, solve_op
from himos_planning.global_planner.node_stats import aggregate_node_stats
from himos_planning.global_planner.op.problem import path_length
from himos_planning.global_planner.reward import calc_info_reward


@dataclass(frozen=True)
class PriorRoute:
    """The offline route: node ids of the micro graph, in visiting order, and its statistics."""

    ids: np.ndarray
    points: np.ndarray
    reward: float
    length: float
    d_rem: float
    n_nodes: int            # nodes with reward > 0 within D_rem of the start (the OP instance)
    solve_s: float           # the offline compute of this call: rewards + ILS + OR-Tools, or reading the cache
    solver: str             # 'ortools' | 'ils'
    ils_reward: float       # reward of the ILS route (OR-Tools' starting point)
    ortools_reward: float   # reward of OR-Tools' final route (-1 if none / infeasible)
    mode: str = "counted"   # 'counted' (work limits) | 'wall_clock' (the paper's literal 100 s)
    clock_bound: bool = False   # the wall clock ended the ILS or the GLS (always in wall-clock mode)
    ils_s: float = 0.0          # wall time of the ILS [s]
    ils_iterations: int = 0
    ils_work: int = 0           # cost-matrix entries the ILS evaluated
    ortools_s: float = 0.0      # wall time of OR-Tools' model and search [s]
    ortools_solutions: int = 0  # solutions of the GLS (counted mode: <= ortools_solution_limit)
    first_solve_s: float = 0.0  # solve time when the route was computed (= solve_s unless cached)
    cached: bool = False        # read from the route cache
    cache_key: str = ""         # its key (counted mode with the cache), else ""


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
                     budget: float, time_limit_s: float | None = None, cache: bool = False,
                     trace: list | None = None, exclude=()) -> PriorRoute:
    """The offline route from ``start`` for a mission of ``budget`` seconds (module docstring):
    D_rem = budget / ``with_prior.route_c``; the regions ``exclude`` (node ids) get no reward.

    ``time_limit_s``: the solve's wall-clock limit.  With ``with_prior.ortools_solution_limit`` > 0
    (counted work) the safety net of the whole solve, default ``with_prior.safety_limit_s``; with
    0 (wall-clock mode, the code before issue 23) the compute limit, default
    ``with_prior.time_limit_s``, shared: the ILS may use up to ``ils_share`` of it, OR-Tools'
    guided local search, started from the ILS route, the rest.

    ``cache``: look the route up in, and store it to, the route cache (:func:`route_cache_dir`;
    counted routes only, and only those the clock did not bind).  ``trace``: the GLS's improving
    solutions (:func:`solve_prior_op_info`; a traced solve bypasses the cache).
    """
    wp = params.with_prior
    counted = wp.ortools_solution_limit > 0
    limit = (wp.safety_limit_s if counted else wp.time_limit_s) if time_limit_s is None else float(time_limit_s)
    t0 = time.perf_counter()
    gp = params.global_planner
    ids, r = prior_rewards(graph, truth, params)
    if len(exclude):
        r = np.where(np.isin(ids, np.asarray(list(exclude), dtype=np.int64)), 0.0, r)
    d_rem = budget / wp.route_c
    xy = np.asarray(start, dtype=float).reshape(-1)[:2]
    pts = graph.centre[ids]
    key, inputs, path = "", None, None
    if cache and counted and trace is None:
        folder = route_cache_dir()
        if folder is not None:
            inputs = route_key_inputs(graph, truth, params, start, budget, exclude)
            key = digest(inputs)
            path = folder / f"{key}.json"
            hit = load(path, key, ids, r, xy, pts, d_rem)
            if hit is not None:
                pos = hit.pop("pos")
                return PriorRoute(ids=ids[pos], points=pts[pos], solve_s=time.perf_counter() - t0, cached=True,
                                  cache_key=key, **{k: hit[k] for k in STORED})
    sd = np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])
    cand = np.flatnonzero((r > 0) & (sd <= d_rem))
    dist = graph.distances(ids[cand], ids[cand])
    ils_cap = limit if counted else wp.ils_share * limit
    t_ils = time.perf_counter()
    ils = solve_op(xy, pts[cand], r[cand], d_rem, np.random.default_rng(gp.seed), dist=dist,
                   start_dist=sd[cand], max_iterations=wp.ils_max_iterations, patience=wp.ils_patience,
                   grasp_starts=wp.ils_grasp_starts, rcl_size=gp.grasp_rcl_size, perturb_max=gp.perturb_max,
                   work_budget=wp.ils_work_budget * 1e6, time_cap=ils_cap)
    ils_s = time.perf_counter() - t_ils
    ils_bound = ils_s > ils_cap           # solve_op checks its cap once per round
    rest = max(limit - (time.perf_counter() - t0), 0.05 * limit)
    ort = solve_prior_op_info(xy, pts[cand], r[cand], d_rem, rest, dist=dist, initial=ils.route,
                              solution_limit=wp.ortools_solution_limit if counted else None, trace=trace)
    route = ort.route
    solve_s = time.perf_counter() - t0
    solver = "ortools"
    feasible = ort.ok and path_length(xy, pts[cand], route) <= d_rem + 1e-6
    rew = float(r[cand][route].sum()) if feasible else -1.0
    if rew < ils.reward - 1e-9:
        route, solver = ils.route, "ils"
    sel = cand[route]
    bound = ils_bound or ort.clock_bound
    out = PriorRoute(ids=ids[sel], points=pts[sel], reward=float(r[sel].sum()),
                     length=path_length(xy, pts[cand], route), d_rem=float(d_rem), n_nodes=int(cand.size),
                     solve_s=solve_s, solver=solver, ils_reward=float(ils.reward), ortools_reward=rew,
                     mode="counted" if counted else "wall_clock", clock_bound=bool(bound), ils_s=ils_s,
                     ils_iterations=int(ils.iterations), ils_work=int(ils.work), ortools_s=ort.wall_s,
                     ortools_solutions=ort.solutions, first_solve_s=solve_s, cache_key=key)
    if counted and bound:
        warn(f"the {limit:g} s wall-clock safety net bound the counted solve ({'ILS' if ils_bound else 'OR-Tools'},"
              f" {ort.solutions} of {wp.ortools_solution_limit} solutions after {solve_s:.1f} s): this route may"
              f" differ between machines and is not cached")
    elif path is not None:
        store(path, key, inputs, out)
    return out
