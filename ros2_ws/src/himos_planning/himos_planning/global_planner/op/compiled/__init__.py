"""SolveOP's construction and moves compiled with numba (issue 23), move for move the numpy search.

The numpy search is :mod:`..construction` and :mod:`..moves`; the modules here mirror them.

A SolveOP call (Sec. IV-C) runs ~600 move evaluations of a few thousand matrix entries each, and
in numpy each evaluation is tens of array operations whose call overhead outweighs the
arithmetic (the solver's own work counter charges 20 000 entries of overhead per evaluation).
Here the greedy insertion, 2-opt, relocate and replace moves are one loop each.

**The same search.**  Every move evaluates the same cost entries with the same floating-point
operations in the same order as the numpy expressions ((a + b) - c, never fused: numba does not
contract without fastmath), picks the same move (argmin / argmax: the first extremum in row-major
order, as numpy's), changes the route the same way and adds the same count to the work counter,
so the ILS takes the same path and stops at the same point.  Route lengths and rewards summed
over the whole route use numpy's own pairwise summation order (:func:`.sums.pairwise_sum`; a plain
loop would differ in the last bits).  A whole descent (:func:`.moves.local_search`: insert, 2-opt,
relocate, insert, replace until nothing changes) is one call, so the ILS pays Python's call
overhead once per round rather than per move.  What stays in numpy: the random draws
(perturbation, the GRASP restricted candidate list, which :func:`.construction.fill_step` stops for).

* :mod:`.construction`  the greedy insertion (and its steps between the GRASP list's random draws);
* :mod:`.moves`         2-opt, relocate, replace, and the whole descent in one call;
* :mod:`.sums`          route lengths and rewards summed in numpy's order.

:func:`warm_up` compiles them (or loads them from numba's cache) once per process.
"""
from __future__ import annotations

import numpy as np

from himos_planning.global_planner.op.compiled.construction import fill_greedy, fill_start, fill_step
from himos_planning.global_planner.op.compiled.moves import local_search, relocate, replace, two_opt
from himos_planning.global_planner.op.compiled.sums import route_reward

_WARM = False


def warm_up() -> None:
    """Compile the moves, or load them from numba's cache, once per process on a tiny instance,
    before a solve starts its wall-clock safety cap (ils.solve_op; loading takes ~0.2 s).  The graph's
    compiled gather (:func:`himos_planning.global_planner.graph.gather`) is warmed with them."""
    global _WARM
    if _WARM:
        return
    from himos_planning.global_planner.graph import gather

    E = np.array([[0.0, 1.0, 1.0, 0.0], [1.0, 0.0, 1.0, 0.0], [1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    r = np.array([1.0, 2.0, 0.0, 0.0])
    seq, cand = np.array([2, 0, 1, 3], dtype=np.int64), np.array([0, 1], dtype=np.int64)
    fill_greedy(E, r, np.array([2, 3], dtype=np.int64), 0.0, 5.0, cand, 1e-9, 1)
    two_opt(E, seq, 2.0, 1)
    relocate(E, seq, 2.0, 1)
    replace(E, r, seq, 2.0, 5.0, cand[:0], np.zeros((0, 0)), 1e-9, 1e-12, 1)
    replace(E, r, seq, 2.0, 5.0, cand, np.zeros((0, 0)), 1e-9, 1e-12, 1)
    route_reward(r, seq)
    gather(E, seq, cand, False)
    local_search(E, r, 2, np.array([2, 3], dtype=np.int64), 0.0, 5.0, cand[:0], 1e-9, 1e-12, 1)
    local_search(E, r, 2, np.array([2, 3], dtype=np.int64), 0.0, 5.0, cand[:1], 1e-9, 1e-12, 1)
    start = np.array([2, 3], dtype=np.int64)
    best_c, best_pred, lb, alive, route, state = fill_start(E, start, 0.0, cand, 1)
    fill_step(E, r, cand, best_c, best_pred, lb, alive, route, state, 0.0, 5.0, 1e-9, 1, -1, 3,
              np.empty(2, dtype=np.int64), np.empty(2))
    _WARM = True
