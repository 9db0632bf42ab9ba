"""``with_prior`` and ``with_prior_paper``: HIMoS's hierarchy with one offline route on the truth (Sec. VI).

:class:`WithPriorPlanner` solves the route when the mission starts (:mod:`.route`, through the
cache), and hands :class:`~.follower.RouteFollower` to the hierarchy as its global planner; the local
planner is HIMoS's, unchanged.  The run record keeps each solve of the route (:meth:`record_extra`).
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from himos_core.params import Params
from himos_core.planner_api import MissionContext
from himos_planning.baselines.with_prior.follower import RouteFollower
from himos_planning.baselines.with_prior.route import PriorRoute, plan_prior_route, prior_graph
from himos_planning.hierarchy import HimosPlanner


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
