"""With Prior's execution: :class:`RouteFollower` walks the fixed offline route as HIMoS's global planner.

**Execution.**  The same receding-horizon Local Planner as HIMoS (same parameters, same
directives), through :class:`~himos_planning.hierarchy.HimosPlanner` with
:meth:`~.planner.WithPriorPlanner.make_global` returning a :class:`RouteFollower` (in-process in
batch runs and behind the local planner node alike): it walks the fixed route in order - v_next =
the next route node, T_local = max(route_c ||e_next||, t_local_min) capped at T_rem as in Alg. 1 -
and reports ``exhausted`` when the route is done (the local planner then continues on information
only).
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

from dataclasses import replace

import numpy as np

from himos_core.params import Params
from himos_core.planner_api import Directive, PlanStats, has_reached, reach_radius, t_local_of
from himos_planning.baselines.with_prior.route import PriorRoute
from himos_planning.global_planner import MultiResolutionGraph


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
