"""The Global Planner (HIMoS Sec. IV, Alg. 1): belief B^S + T_rem -> directive (v_next, T_local).

One :meth:`GlobalPlanner.plan` call is Alg. 1:

1. lines 2-5  ``IsBlockObserved`` / ``SplitMacroBlock`` on the persistent graph  (graph.py)
2. line 6     ``AggregateNodeStats`` over V_micro                                 (node_stats.py)
3. line 7     ``TrainGP`` and the posterior (mu_i, sigma_i^2) over V_opt          (gp.py)
4. lines 8-9  ``CalcInfoReward``, Eq. (5)                                          (reward.py)
              (``reward_mode: unsampled``, issue 36: the expected unsampled targets   (unsampled.py))
5. lines 10-11 D_rem = T_rem / c and ``SolveOP`` from the vehicle position         (op/ils.py)
6. lines 12-13 v_next = first node of pi*, T_local = c ||e_next||

With ``t_local_mode: dynamics`` (issue 26) lines 10 and 13 price time with the vehicle model
instead of c: the OP's budget is T_rem [s], its costs are reach and dwell times, and T_local is
v_next's reach time from the current pose and heading plus its dwell (time_budget.py).

**Visited set** (V_visit of Eq. 5).  The planner keeps it: :meth:`mark_visited` adds the node
the vehicle reached (the caller calls it when :meth:`has_reached` is true); ``visited_ids`` given
to :meth:`plan` are merged in (a restarted node passes the ids it persisted).  When a visited
*macro* node is later split, only the micro child containing the point where the vehicle
reached it counts as visited; the others do not.  Reaching a macro node means the vehicle got
within ~2 m of its centre and its 1 m down-looking camera saw a strip of it; the rest of the
region was only seen by the FLS - which is what makes it split - and its micro nodes are the
high-fidelity exploitation targets that splitting is for (Sec. IV-A).  Marking all four children
visited would zero the reward of every region the vehicle explored early and leave nothing to
exploit.  If the reach point is unknown (``mark_visited`` without a position and no matching
``has_reached``, or ids given through ``visited_ids``), no child inherits the visit: the ids the
caller lists are taken literally, so a restarted planner given the persisted macro *and* micro
ids reproduces the visited set exactly.

**HasReached.**  The vehicle *enters the region* of v_next (Sec. III: it "reaches the region"):
``max(|x - x_v|, |y - y_v|) <= max(reach_radius_factor * half_size, reach_min_radius)``, the
region's own square with the default factor 1 (``half_size`` is half the shorter side, so a
partial region at the map edge uses the square of its shorter side around its centroid); the
0.5 m floor (half the DLC footprint) keeps tiny partial regions reachable.  :func:`has_reached`
is the one implementation; the hierarchy, this planner and the With Prior follower call it.
(Before issue 15 the vehicle had to be inside the disc inscribed in the square.)

**Edge cases.**

* No reward left (every node of V_opt visited, or r_i = 0): ``exhausted=True``, ``v_next`` = the
  vehicle position, id -1, level ``"none"``, ``t_local = 0``; the caller decides (hold, end, or
  replan later as new evidence splits regions).  :meth:`has_reached` is False for it.
* D_rem shorter than the distance to every rewarding node (end of mission): the nearest
  rewarding node is returned with ``over_budget=True`` and an empty route, so the vehicle keeps
  working towards the closest opportunity until the mission ends.
* T_local = max(c ||e_next||, ``t_local_min``), capped at T_rem (a local budget never runs past
  the mission end).  ``t_local_min`` = 12 s = c x micro size: when v_next is (almost) under the
  vehicle - it is already inside the region - T_local = c ||e|| would be ~0 and leave the Local
  Planner no horizon; 12 s is the budget of crossing one micro region.  In ``dynamics`` mode
  T_local = T_reach + T_dwell capped at T_rem, with no floor: inside the region T_reach = 0 and
  HasReached ends the directive at the next step; the over-budget rule takes the rewarding node
  of least reach time.
* A map of one (possibly partial) macro region works like any other: one node.
* Negative or non-finite ``t_remaining`` and a non-finite pose raise ``ValueError``.
  ``t_remaining = 0`` is valid (D_rem = 0: the over-budget rule applies).

**Determinism.** Each call uses a fresh ``numpy.random.default_rng(seed)``, so a call's result is
a function of (pose, belief, T_rem, visited set, graph state, seed) - the same inputs give the
same directive, in a batch run or after a node restart - provided the ILS wall-clock cap does not
bind (it is a safety stop well above the typical solve time).
"""
from __future__ import annotations

import dataclasses
import math
import time

from typing import Iterable, Mapping

import numpy as np

from himos_core.planner_api import Directive, PlanStats, has_reached, reach_radius, t_local_of
from himos_core.world.grid import GridSpec
from himos_planning.global_planner.gp import sq_exp_kernel, train_gp
from himos_planning.global_planner.graph import MACRO, MICRO, MultiResolutionGraph, PairCache
from himos_planning.global_planner.node_stats import aggregate_node_stats, belief_layers
from himos_planning.global_planner.op.compiled import warm_up
from himos_planning.global_planner.op.ils import solve_op
from himos_planning.global_planner.params import GlobalPlannerParams, global_params_from_dict
from himos_planning.global_planner.reward import calc_info_reward
from himos_planning.global_planner.time_budget import (dwell_time, expected_unsampled_targets, op_costs, reach_time,
                                                       t_local_dynamics, vehicle_model_of)
from himos_planning.global_planner.unsampled import empirical_prior_mean, gathered_share, unsampled_reward

__all__ = ["GlobalPlanner"]


def _resolve_params(params) -> GlobalPlannerParams:
    """GlobalPlannerParams from: None (defaults), GlobalPlannerParams, a mapping (the YAML block),
    or a parameter object with a ``global_planner`` attribute (himos_core Params; any dataclass
    with these field names works, it is re-validated here)."""
    if params is None:
        return GlobalPlannerParams()
    if isinstance(params, GlobalPlannerParams):
        params.check()
        return params
    if isinstance(params, Mapping):
        return global_params_from_dict(params)
    if not hasattr(params, "global_planner"):
        raise TypeError(f"params must be GlobalPlannerParams, a mapping or Params, got {type(params).__name__}")
    inner = params.global_planner
    if inner is None:
        return GlobalPlannerParams()
    if isinstance(inner, GlobalPlannerParams):
        inner.check()
        return inner
    if dataclasses.is_dataclass(inner):
        return global_params_from_dict(dataclasses.asdict(inner))
    if isinstance(inner, Mapping):
        return global_params_from_dict(inner)
    raise TypeError(f"params.global_planner must be a dataclass or mapping, got {type(inner).__name__}")


class GlobalPlanner:
    """Event-triggered Global Planner (Alg. 1) over a persistent multi-resolution graph."""

    def __init__(self, grid: GridSpec, params=None, seed: int | None = None):
        self.params = p = _resolve_params(params)
        self.model = vehicle_model_of(params)      # dt, v_max, omega_max, L_DLC: t_local_mode 'dynamics'
        self.grid = grid
        self.graph = MultiResolutionGraph(grid, p.macro_size, p.micro_size, p.split_threshold)
        if seed is None:
            seed = p.seed
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        self.seed = int(seed)
        self.visited = np.zeros(self.graph.n_all, dtype=bool)
        self._reach_point: dict[int, np.ndarray] = {}
        self._last_reach: tuple[int, np.ndarray] | None = None
        self._kernel = PairCache(self.graph.centre,
                                 lambda pa, pb: sq_exp_kernel(pa, pb, self.params.gp_length_scale, self.params.gp_signal_variance),
                                 self.graph.CACHE_LIMIT)   # k(p_a, p_b) between node centroids (ids)
        self.calls = 0
        #: fleet allocation (issue 38): ``taken() -> (node ids, reward factors)`` of the regions
        #: other vehicles have chosen; None for a lone vehicle (himos_planning/fleet.py)
        self.taken = None
        warm_up()                 # the compiled OP moves, once per process (not in the first call)

    # -- visited set ----------------------------------------------------------------------
    def mark_visited(self, node_id: int, position: np.ndarray | None = None) -> None:
        """Add node ``node_id`` to V_visit; ``position`` = where the vehicle reached it.

        Without ``position``, the pose of the last :meth:`has_reached` that was true for this
        node is used (if any).  The reach point decides which micro child inherits the visit
        when a macro node is split later (module docstring).
        """
        i = self._check_id(node_id)
        if position is not None and self.visited[i] and i in self._reach_point:
            # already marked from this very point (serve_plan merges every reach at every call):
            # marking again would store the same point and make the same child visited
            pos = np.asarray(position, dtype=np.float64).ravel()[:2]
            prev = self._reach_point[i]
            if pos.shape == (2,) and pos[0] == prev[0] and pos[1] == prev[1]:
                return
        self.visited[i] = True
        if position is None and self._last_reach is not None and self._last_reach[0] == i:
            position = self._last_reach[1]
        if position is not None:
            pos = np.asarray(position, dtype=np.float64).ravel()[:2]
            if pos.shape != (2,) or not np.all(np.isfinite(pos)):
                raise ValueError(f"position must be finite (x, y), got {position!r}")
            self._reach_point[i] = pos
            if i < self.graph.n_macro and self.graph.split[i]:
                self._inherit(np.array([i]))

    def visited_ids(self) -> np.ndarray:
        """All visited node ids (macro and micro), for persisting across restarts."""
        return np.flatnonzero(self.visited)

    def _check_id(self, node_id) -> int:
        if isinstance(node_id, bool) or not isinstance(node_id, (int, np.integer)):
            raise ValueError(f"node id must be an integer, got {node_id!r}")
        i = int(node_id)
        if not 0 <= i < self.graph.n_all:
            raise ValueError(f"node id {i} is outside 0..{self.graph.n_all - 1}")
        return i

    def _inherit(self, macro_ids: np.ndarray) -> None:
        """Visited macro nodes just split: the child containing the reach point is visited."""
        g = self.graph
        for m in macro_ids:
            m = int(m)
            if not self.visited[m] or m not in self._reach_point:
                continue
            kids = g.children(m)
            d = np.linalg.norm(g.centre[kids] - self._reach_point[m], axis=1)
            inside = g.node_at(self._reach_point[m], MICRO)
            child = inside if inside in kids else int(kids[int(np.argmin(d))])
            self.visited[child] = True

    # -- HasReached -----------------------------------------------------------------------
    def reach_radius(self, half_size: float) -> float:
        return reach_radius(self.params, half_size)

    def has_reached(self, pose: np.ndarray, directive: Directive) -> bool:
        """HasReached (module docstring); remembers the reach point for :meth:`mark_visited`."""
        xy = self._position(pose)
        reached = has_reached(xy, directive)
        if reached:
            self._last_reach = (int(directive.v_next_id), xy)
        return reached

    # -- Alg. 1 -----------------------------------------------------------------------------
    @staticmethod
    def _position(pose) -> np.ndarray:
        a = np.asarray(pose, dtype=np.float64).ravel()
        if a.shape[0] not in (2, 3):
            raise ValueError(f"pose must be [x, y] or [x, y, theta], got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"pose must be finite, got {a.tolist()}")
        return a[:2].copy()

    def posterior(self, belief, layers: tuple[np.ndarray, np.ndarray] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Alg. 1 lines 6-7 on the current graph: (ids of V_opt, mu, sigma^2), no splitting.
        ``layers``: ``belief_layers(belief)`` when the caller has them already."""
        p = self.params
        g = self.graph
        prob, var = belief_layers(belief) if layers is None else layers
        ids = g.active_ids()
        stats = aggregate_node_stats(g, prob, var)
        micro = stats.ids
        gram = self._kernel(micro, micro) if micro.size else None
        m0 = empirical_prior_mean(stats.rho, p.gp_prior_mean) if p.gp_prior_mode == "empirical" else p.gp_prior_mean
        gp = train_gp(stats.points, stats.rho, stats.nu2, p.gp_length_scale, p.gp_signal_variance,
                      m0, p.gp_jitter, gram=gram, overwrite_gram=True)   # gram: a fresh gather
        cross = self._kernel(micro, ids) if micro.size else None
        mu, s2 = gp.predict(g.centre[ids], cross=cross, overwrite_cross=True)     # cross: a fresh gather
        return ids, mu, s2

    def plan(self, pose: np.ndarray, belief, t_remaining: float,
             visited_ids: Iterable[int] | None = None) -> Directive:
        """Alg. 1: the next target region v_next and local budget T_local.

        ``pose`` is [x, y] or [x, y, theta] (map frame), ``belief`` a :class:`Belief` (or a flat
        B^S array), ``t_remaining`` = T_rem [s]; ``visited_ids`` are merged into the visited set.
        """
        t0 = time.perf_counter()
        xy = self._position(pose)
        try:
            t_rem = float(t_remaining)
        except (TypeError, ValueError):
            raise ValueError(f"t_remaining must be a number of seconds, got {t_remaining!r}") from None
        if not math.isfinite(t_rem) or t_rem < 0:
            raise ValueError(f"t_remaining must be a finite number of seconds >= 0, got {t_remaining!r}")
        if visited_ids is not None:
            for i in visited_ids:
                self.visited[self._check_id(i)] = True
        p = self.params
        g = self.graph
        self.calls += 1

        # 1. construct graph (lines 2-5)
        prob, var = belief_layers(belief)
        new = g.update(var)
        self._inherit(new)
        t1 = time.perf_counter()

        # 2. reward field (lines 6-9)
        ids, mu, s2 = self.posterior(prob, layers=(prob, var))
        visited = self.visited[ids]
        if p.reward_mode == "unsampled":       # issue 36: what is left to find (unsampled.py)
            reward, _ = unsampled_reward(g, ids, mu, s2, visited, belief, prob, p.beta)
        else:
            reward = calc_info_reward(mu, s2, g.area[ids], visited, p.beta, p.micro_size)
            if p.timeout_mode == "keep":       # a kept region is worth what its DLC has not yet seen
                reward = reward * (1.0 - gathered_share(g, ids, belief))
        if self.taken is not None:             # sequential allocation: what the others will gather
            taken_ids, factors = self.taken()
            if len(taken_ids):
                fac = np.ones(g.n_all)
                np.minimum.at(fac, np.asarray(taken_ids, dtype=np.int64), np.asarray(factors, dtype=np.float64))
                reward = reward * fac[ids]
        t2 = time.perf_counter()

        # 3. OP (lines 10-11)
        pts = g.centre[ids]
        start_dist = np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])
        rng = np.random.default_rng(self.seed)
        rewarding = reward > 0.0
        ils = dict(max_iterations=p.ils_max_iterations, patience=p.ils_patience, grasp_starts=p.grasp_starts,
                   rcl_size=p.grasp_rcl_size, perturb_max=p.perturb_max, work_budget=p.ils_work_budget * 1e6,
                   time_cap=p.ils_time_cap)
        dynamics = p.t_local_mode == "dynamics"
        if dynamics:
            # the budget in seconds, the route's cost in seconds of the same model (time_budget.py)
            d_rem = t_rem
            radii = np.maximum(p.reach_radius_factor * g.half_size[ids], p.reach_min_radius)   # HasReached's squares
            t_reach = reach_time(np.asarray(pose, dtype=np.float64).ravel(), pts, radii, self.model)
            n_exp, n_open = expected_unsampled_targets(g, ids, mu, belief, prob)
            t_dwell = dwell_time(n_exp, n_open, g.grid.resolution, self.model)
            nearness = t_reach
            sub = np.flatnonzero(rewarding & (t_reach + t_dwell <= d_rem + 1e-9))
            c_start, c_edge, c_end = op_costs(t_reach[sub], t_dwell[sub], g.distances(ids[sub], ids[sub]),
                                              self.model.v_max)
            res = solve_op(xy, pts[sub], reward[sub], d_rem, rng, dist=c_edge, start_dist=c_start, end_cost=c_end,
                           **ils)
        else:
            d_rem = t_rem / p.c
            nearness = start_dist
            reach = rewarding & (start_dist <= d_rem + 1e-9)
            sub = np.flatnonzero(reach)
            res = solve_op(xy, pts[sub], reward[sub], d_rem, rng,
                           dist=g.distances(ids[sub], ids[sub]), start_dist=start_dist[sub], **ils)
        t3 = time.perf_counter()
        route_local = sub[res.route]

        over_budget = False
        if route_local.size == 0 and rewarding.any():
            # D_rem shorter than the distance (dynamics: the time) to every rewarding node: the nearest one
            cand = np.flatnonzero(rewarding)
            route_local = cand[[int(np.argmin(nearness[cand]))]]
            over_budget = True

        def stats(route_reward: float, route_length: float) -> PlanStats:
            return PlanStats(
                solve_time=time.perf_counter() - t0, gp_time=t2 - t1, op_time=t3 - t2, graph_time=t1 - t0,
                n_nodes=int(ids.size), n_macro=int(np.count_nonzero(ids < g.n_macro)),
                n_micro=int(np.count_nonzero(ids >= g.n_macro)), n_visited=int(visited.sum()),
                n_candidates=int(sub.size), n_split=int(new.size), d_rem=float(d_rem),
                route_reward=float(route_reward), route_length=float(route_length),
                iterations=int(res.iterations))

        if route_local.size == 0:
            return Directive.none_left(xy, stats(0.0, 0.0))

        # 4. v_next <- pi*.pop(), T_local = c ||e_next|| (lines 12-13); dynamics: reach + dwell
        first = int(route_local[0])
        v_id = int(ids[first])
        e_next = float(start_dist[first])
        rest = ids[route_local[1:]]
        route_len = float(res.length) if not over_budget else e_next
        split = {}
        if dynamics:
            t_local = t_local_dynamics(t_reach[first], t_dwell[first], t_rem)
            split = dict(t_reach=float(t_reach[first]), t_dwell=float(t_dwell[first]))
        else:
            t_local = t_local_of(p, e_next, t_rem)
        return Directive.to_region(p, g.centre[v_id], v_id, MACRO if v_id < g.n_macro else MICRO,
                                   float(g.half_size[v_id]), t_local, g.centre[rest], rest,
                                   stats(float(reward[route_local].sum()), route_len), over_budget=over_budget,
                                   **split)
