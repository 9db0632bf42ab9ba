"""With Prior: the upper-bound baseline of HIMoS Sec. VI (knows the true substrate density).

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
2. Google OR-Tools routing (:func:`solve_prior_op`), the "standard solver" of the paper, started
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

**Route cache.**  A counted route is stored, and found again, under a key of everything it is
a function of: the map's substrate and grid (SHA-256 of the bits), the graph's split state, the
start position, the mission budget, the with_prior values the counted solve reads (all but
``time_limit_s``, ``ils_share`` and ``safety_limit_s``, which only matter when the clock binds -
such routes are not stored), the global-planner values that shape the graph, the rewards and
the ILS (``macro_size, micro_size, split_threshold, beta, c, seed, grasp_rcl_size,
perturb_max``), the source text of the modules that compute it (this one and every module of
the global planner package: graph, node statistics, reward, the ILS and its compiled moves) and
the OR-Tools, numpy and numba versions.  One JSON file per key in
``$HIMOS_CACHE_DIR/with_prior/``; without ``HIMOS_CACHE_DIR``,
``$XDG_CACHE_HOME/himos/with_prior/``, by default ``~/.cache/himos/with_prior/``.  ``HIMOS_CACHE_DIR=off`` (or empty) disables the cache.  Deleting
the folder is always safe.  A file that cannot be read, or whose key, checksum, node ids, reward
or length do not match what the current inputs give, prints one warning line and the route is
solved again (and the file rewritten); a file that cannot be written prints one warning line.
:class:`WithPriorPlanner` uses the cache; :func:`plan_prior_route` only with ``cache=True``.

**Execution.**  The same receding-horizon Local Planner as HIMoS (same parameters, same
directives), through :class:`HimosPlanner` with :meth:`make_global` returning a
:class:`RouteFollower` (in-process in batch runs and behind the local planner node alike): it walks the fixed route in order - v_next = the next route node,
T_local = max(route_c ||e_next||, t_local_min) capped at T_rem as in Alg. 1 - and reports
``exhausted`` when the route is done (the local planner then continues on information only).
This is Alg. 1's rule in both ``global_planner.t_local_mode`` settings (issue 26): the route is the
offline OP under D_rem = T_total / route_c, and directives that priced time with the vehicle model
along a route priced by route_c would set the two levels against each other; the option is HIMoS's
global planner's, and With Prior stays the paper's baseline.

**Re-solve** (``with_prior.resolve_ahead_s`` > 0, issue 35's variant): when the route is
exhausted, or the vehicle leaves a node more than that many seconds before the route's schedule
(the solve time plus route_c x the route length up to it), the route is solved again on the true
prior from the current position with the time left, D = T_rem / route_c, the regions already
left excluded.  Still offline knowledge and the same solver, with no belief in it; a re-solve
that finds no route ends the re-solving.
HasReached is the global planner's (reach radius 1 m for a micro region); a node whose
T_local runs out is skipped (HimosPlanner marks it visited), never revisited.  The offline
compute of the run (the solve, or reading the cached route) is the one entry of
``timings.global_solve_s``.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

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
#: Version of the cache files' layout and key; bump it when either changes.
CACHE_VERSION = 2
#: The with_prior / global_planner values a counted route depends on (module docstring).
ROUTE_WITH_PRIOR_KEYS = ("ortools_solution_limit", "ils_grasp_starts", "ils_max_iterations", "ils_patience",
                         "ils_work_budget", "route_c")
ROUTE_GLOBAL_KEYS = ("macro_size", "micro_size", "split_threshold", "beta", "seed", "grasp_rcl_size",
                     "perturb_max")
#: Source whose text keys the cache (an edit invalidates it): this module and every module of the
#: global planner package (graph, node statistics, reward, ILS and its compiled moves, and any added).
_ROUTE_PACKAGES = ("himos_planning.global_planner",)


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


# -- the route cache (module docstring) ---------------------------------------------------------
def route_cache_dir() -> Path | None:
    """Folder of the cached routes: ``$HIMOS_CACHE_DIR/with_prior``, else
    ``${XDG_CACHE_HOME:-~/.cache}/himos/with_prior``; None when ``HIMOS_CACHE_DIR`` is ``off``,
    ``none``, ``0`` or empty (no cache)."""
    env = os.environ.get("HIMOS_CACHE_DIR")
    if env is not None:
        if env.strip().lower() in ("", "off", "none", "0"):
            return None
        return Path(env).expanduser() / "with_prior"
    base = os.environ.get("XDG_CACHE_HOME") or "~/.cache"
    return Path(base).expanduser() / "himos" / "with_prior"


def route_sources() -> list[Path]:
    """The source files whose text keys the cache (:data:`_ROUTE_PACKAGES`)."""
    import importlib

    files = [Path(__file__)]
    for name in _ROUTE_PACKAGES:
        files += sorted(Path(importlib.import_module(name).__file__).parent.glob("*.py"))
    return files


@functools.lru_cache(maxsize=1)
def _code_sha256() -> str:
    h = hashlib.sha256()
    for f in route_sources():
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _version(dist: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return None


def _sha256_bits(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a, dtype=bool)
    return hashlib.sha256(repr(a.shape).encode() + np.packbits(a).tobytes()).hexdigest()


def route_key_inputs(graph: MultiResolutionGraph, truth: SeabedWorld, params: Params, start: np.ndarray,
                     budget: float, exclude=()) -> dict:
    """Everything a counted route is a function of (module docstring), as a JSON-able mapping."""
    import ortools

    g = graph.grid
    xy = np.asarray(start, dtype=float).reshape(-1)[:2]
    return {
        "version": CACHE_VERSION,
        "substrate_sha256": _sha256_bits(truth.substrate),
        "grid": [int(g.width), int(g.height), float(g.resolution), float(g.origin_x), float(g.origin_y)],
        "split_sha256": _sha256_bits(graph.split),
        "start_xy": [float(xy[0]), float(xy[1])],
        "budget_s": float(budget),
        "exclude": sorted(int(i) for i in exclude),
        "with_prior": {k: getattr(params.with_prior, k) for k in ROUTE_WITH_PRIOR_KEYS},
        "global_planner": {k: getattr(params.global_planner, k) for k in ROUTE_GLOBAL_KEYS},
        "code_sha256": _code_sha256(),
        "ortools": ortools.__version__,
        "numpy": np.__version__,
        "numba": _version("numba"),               # the ILS's compiled moves
    }


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()


def route_key(graph: MultiResolutionGraph, truth: SeabedWorld, params: Params, start: np.ndarray,
              budget: float, exclude=()) -> str:
    """The cache key of a counted route: SHA-256 of :func:`route_key_inputs`."""
    return _digest(route_key_inputs(graph, truth, params, start, budget, exclude))


_STORED = ("reward", "length", "d_rem", "n_nodes", "solver", "ils_reward", "ortools_reward", "mode", "clock_bound",
           "ils_s", "ils_iterations", "ils_work", "ortools_s", "ortools_solutions", "first_solve_s")


def _warn(message: str) -> None:
    print(f"with_prior: warning: {message}", file=sys.stderr, flush=True)


def _store(path: Path, key: str, inputs: dict, route: PriorRoute) -> None:
    body = {"ids": [int(i) for i in route.ids], **{k: getattr(route, k) for k in _STORED}}
    doc = {"version": CACHE_VERSION, "key": key, "inputs": inputs, "route": body, "route_sha256": _digest(body)}
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem[:16]}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "w") as fh:
            json.dump(doc, fh, indent=1)
        os.replace(tmp, path)            # atomic: a reader never sees half a file
    except OSError as exc:
        _warn(f"route cache {path}: not written ({exc.strerror or exc}); the route is solved each time")
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def _load(path: Path, key: str, ids: np.ndarray, r: np.ndarray, xy: np.ndarray, pts_all: np.ndarray,
          d_rem: float) -> dict | None:
    """The stored route, checked against the current inputs; None (and one warning line) if the file
    is unreadable or does not match; None without a word if there is none."""
    try:
        raw_bytes = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as exc:
        _warn(f"route cache {path}: unreadable ({exc.strerror or exc}); solving the route again")
        return None
    try:
        doc = json.loads(raw_bytes.decode("utf-8"))
        body = doc["route"]
        if doc.get("version") != CACHE_VERSION or doc.get("key") != key:
            raise ValueError("its key is not this route's")
        if doc.get("route_sha256") != _digest(body):
            raise ValueError("checksum mismatch")
        raw = body["ids"]
        if not all(isinstance(i, int) and not isinstance(i, bool) for i in raw):
            raise ValueError("node ids are not integers")
        route_ids = np.asarray(raw, dtype=np.int64)
        pos = np.searchsorted(ids, route_ids)
        if (route_ids.size and (pos.max() >= ids.size or np.any(ids[np.minimum(pos, ids.size - 1)] != route_ids))
                or np.unique(route_ids).size != route_ids.size):
            raise ValueError("node ids are not distinct micro regions of this graph")
        reward = float(r[pos].sum())
        length = path_length(xy, pts_all[pos], np.arange(pos.size))
        if reward != body["reward"] or length != body["length"] or length > d_rem + 1e-6 or np.any(r[pos] <= 0):
            raise ValueError("its reward or length is not what the map gives")
        for k in _STORED:
            body[k]                                           # noqa: B018  (present)
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        _warn(f"route cache {path}: corrupt ({exc}); solving the route again")
        return None
    return {**body, "pos": pos}


# -- the solve ---------------------------------------------------------------------------------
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
            key = _digest(inputs)
            path = folder / f"{key}.json"
            hit = _load(path, key, ids, r, xy, pts, d_rem)
            if hit is not None:
                pos = hit.pop("pos")
                return PriorRoute(ids=ids[pos], points=pts[pos], solve_s=time.perf_counter() - t0, cached=True,
                                  cache_key=key, **{k: hit[k] for k in _STORED})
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
        _warn(f"the {limit:g} s wall-clock safety net bound the counted solve ({'ILS' if ils_bound else 'OR-Tools'},"
              f" {ort.solutions} of {wp.ortools_solution_limit} solutions after {solve_s:.1f} s): this route may"
              f" differ between machines and is not cached")
    elif path is not None:
        _store(path, key, inputs, out)
    return out


class RouteFollower:
    """GlobalPlanner's interface (plan / has_reached / mark_visited) over a fixed route.

    ``route_c`` prices each directive, T_local = route_c ||e_next|| (:func:`t_local_of` with it in
    place of c).  ``resolver(xy, t_remaining, exclude) -> PriorRoute``, when given, is called when
    the route is exhausted or the vehicle is more than ``ahead_s`` ahead of the route's schedule
    (module docstring, Re-solve); ``t_total`` is the mission budget, to read the clock from T_rem.
    """

    def __init__(self, graph: MultiResolutionGraph, route: PriorRoute, params: Params, route_c: float | None = None,
                 resolver=None, ahead_s: float = 0.0, t_total: float | None = None):
        self.graph = graph
        self.params = params.global_planner
        self.route_c = float(params.with_prior.route_c if route_c is None else route_c)
        self._gp_route = replace(self.params, c=self.route_c)       # t_local_of reads c
        self.resolver = resolver
        self.ahead_s = float(ahead_s)
        self.t_total = t_total
        self.marked: list[int] = []               # node ids, in the order they were left
        self.routes: list[tuple[float, PriorRoute]] = []    # (mission time, route) of each solve
        self._start(route, 0.0)

    def _start(self, route: PriorRoute, t: float) -> None:
        self.route = route
        self.i = 0                                # index of v_next in the route
        self.routes.append((t, route))
        # The route's schedule: it plans to leave node k at t + route_c x (its length up to k), the
        # sum of the directives' T_local; the first leg, from the solve's position, is the route's
        # length less its legs between nodes.
        pts = np.asarray(route.points, dtype=float).reshape(-1, 2)
        legs = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
        self._t0 = t
        self._cum = max(float(route.length) - float(legs.sum()), 0.0) + np.concatenate([[0.0], np.cumsum(legs)])

    def _ahead_of_schedule_s(self, t: float) -> float:
        """How long before the route's planned time the vehicle left node i - 1 (0 before any)."""
        if self.i == 0 or len(self.route.ids) == 0:
            return 0.0
        return self._t0 + self.route_c * float(self._cum[self.i - 1]) - t

    def _maybe_resolve(self, xy: np.ndarray, t_remaining: float) -> None:
        if self.resolver is None or self.t_total is None:
            return
        t = self.t_total - t_remaining
        exhausted = self.i >= len(self.route.ids)
        if not (exhausted or self._ahead_of_schedule_s(t) > self.ahead_s):
            return
        route = self.resolver(xy, t_remaining, tuple(self.marked))
        if len(route.ids) == 0:
            self.resolver = None                  # nothing left to route to: stop asking
            if not exhausted:
                return
        self._start(route, t)

    def reach_radius(self, half_size: float) -> float:
        return reach_radius(self.params, half_size)

    def plan(self, pose: np.ndarray, belief, t_remaining: float) -> Directive:
        xy = np.asarray(pose, dtype=float)[:2]
        p = self._gp_route
        self._maybe_resolve(xy, t_remaining)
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
    """HIMoS's hierarchy with the global planner replaced by one offline route on the truth.

    ``literal``: the paper's reading (``with_prior_paper``): route_c = the global planner's c, and
    no re-solve, whatever the parameter file says."""

    name = "with_prior"
    needs_ground_truth = True

    def __init__(self, time_limit_s: float | None = None, cache: bool = True, literal: bool = False) -> None:
        super().__init__()
        self._time_limit = time_limit_s
        self._cache = cache                      # the route cache (module docstring)
        self.literal = bool(literal)
        if self.literal:
            self.name = "with_prior_paper"
        self.prior: PriorRoute | None = None

    def route_params(self, params: Params) -> Params:
        """The parameters the route is solved and followed with (``literal``: route_c = c, no re-solve)."""
        if not self.literal:
            return params
        return replace(params, with_prior=replace(params.with_prior, route_c=params.global_planner.c,
                                                  resolve_ahead_s=0.0))

    def make_global(self, ctx: MissionContext) -> RouteFollower:
        if ctx.truth is None:
            raise ValueError("With Prior needs the ground truth (needs_ground_truth = True)")
        params = self.route_params(ctx.params)
        graph = prior_graph(ctx.grid, params)
        self.prior = plan_prior_route(graph, ctx.truth, params, ctx.start, ctx.budget, self._time_limit,
                                      cache=self._cache)
        resolver, self._resolve_s, self._resolve_ahead = None, [], params.with_prior.resolve_ahead_s
        if params.with_prior.resolve_ahead_s > 0:
            def resolver(xy, t_remaining, exclude):
                t0 = time.perf_counter()
                route = plan_prior_route(graph, ctx.truth, params, xy, t_remaining, self._time_limit,
                                         cache=self._cache, exclude=exclude)
                self._resolve_s.append(time.perf_counter() - t0)
                return route
        return RouteFollower(graph, self.prior, params, resolver=resolver,
                             ahead_s=params.with_prior.resolve_ahead_s, t_total=ctx.budget)

    def record_extra(self) -> dict:
        """What a run record keeps of the offline routes (``planner_info``): each solve's time,
        length, budget D, reward and solve cost, and the share of the flown route's length."""
        f = self.follower
        return {"route_c": f.route_c, "resolve_ahead_s": self._resolve_ahead,
                "routes": [{"t": round(float(t), 3), "length_m": round(float(r.length), 3), "d_m": round(float(r.d_rem), 3),
                            "nodes": int(len(r.ids)), "reward": round(float(r.reward), 6), "solver": r.solver,
                            "solve_s": round(float(r.first_solve_s), 3), "cached": bool(r.cached),
                            "ortools_solutions": int(r.ortools_solutions)} for t, r in f.routes],
                "left": len(f.marked)}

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
        n, k = len(self.timings.global_solve_s), len(self._resolve_s)
        super()._ask_global(t, pose, belief)
        del self.timings.global_solve_s[n:]     # walking the fixed route is not a solve; a re-solve is
        self.timings.global_solve_s.extend(self._resolve_s[k:])
