"""``SolveOP``: the Iterated Local Search of HIMoS Sec. IV-C, initialised by randomised greedy construction.

:func:`solve_op` builds ``grasp_starts`` routes (:mod:`.construction`: the first pure greedy, the
others from a restricted candidate list), takes each to a local optimum (:meth:`_Search.local_search`:
insertion and the :mod:`.moves`), then iterates:

**Perturbation** - drop a random segment, or random scattered nodes (1, 2, .. ``perturb_max``
nodes, cycling while the search stalls, back to 1 after an improvement), refill without the
dropped nodes, then local search again; accept when the reward does not decrease.  The best
solution seen is returned.

All randomness comes from the ``numpy.random.Generator`` passed in, so runs repeat exactly
(as long as the wall-clock cap ``time_cap`` does not bind).

The moves run compiled (:mod:`.compiled`, issue 23: ~3x faster per solve); they evaluate the
same entries with the same operations and pick the same moves as the numpy methods of
:class:`_Search`, which stay as the reference (``solve_op(..., compiled=False)``): the result,
the ILS rounds and the work counter are equal (tested).  Compiled, a whole local search is one
call and the GRASP construction runs compiled between its random draws.
"""
from __future__ import annotations

import math
import time

import numpy as np

from himos_planning.global_planner.op.compiled import moves as kernels, warm_up
from himos_planning.global_planner.op.construction import Construction
from himos_planning.global_planner.op.moves import Moves
from himos_planning.global_planner.op.problem import EPS, GAIN, OVERHEAD, OPResult, candidates, distances, path_length

__all__ = ["OPResult", "solve_op", "path_length"]

_NO_FORBID = np.zeros(0, dtype=np.int64)


class _Search(Construction, Moves):
    """One ILS run: the construction and the moves (:class:`~.problem.SearchState` and its stages),
    the descent to a local optimum and the perturbation."""

    def local_search(self, seq: np.ndarray, length: float, forbid: np.ndarray | None = None):
        """Insert (without ``forbid``), then 2-opt, relocate, insert, replace to a local optimum."""
        if self.compiled:          # the loop below in one compiled call (compiled.moves.local_search)
            seq, length, work = kernels.local_search(self.E, self.r, self.n, seq, length, self.budget,
                                                     _NO_FORBID if forbid is None else forbid, EPS, GAIN,
                                                     OVERHEAD)
            self.work += work
            return seq, length
        seq, length, _, _ = self.fill(seq, length, 1, forbid)
        while True:
            seq, length, _ = self.two_opt(seq, length)
            seq, length, _ = self.relocate(seq, length)
            seq, length, added, cache = self.fill(seq, length)
            seq, length, swapped = self.replace(seq, length, cache)
            if not (added or swapped):
                break
        return seq, self.length(seq)

    def perturb(self, seq: np.ndarray, strength: int) -> tuple[np.ndarray, np.ndarray]:
        k = seq.size - 2
        s = min(strength, k)
        rng = self.rng
        if rng.random() < 0.5:
            i = int(rng.integers(1, k - s + 2))
            removed = seq[i:i + s].copy()
            seq = np.concatenate([seq[:i], seq[i + s:]])
        else:
            pos = 1 + rng.choice(k, size=s, replace=False)
            removed = seq[pos]
            keep = np.ones(seq.size, dtype=bool)
            keep[pos] = False
            seq = seq[keep]                      # np.delete(seq, pos)
        return seq, removed


def _better(r1: float, l1: float, r2: float, l2: float) -> bool:
    return r1 > r2 + GAIN or (abs(r1 - r2) <= GAIN and l1 < l2 - 1e-10)


def solve_op(start: np.ndarray, points: np.ndarray, rewards: np.ndarray, budget: float,
             rng: np.random.Generator | None = None, *, dist: np.ndarray | None = None,
             start_dist: np.ndarray | None = None, max_iterations: int = 200, patience: int = 50,
             grasp_starts: int = 2, rcl_size: int = 3, perturb_max: int = 4,
             work_budget: float = 15e6, time_cap: float = 0.3, compiled: bool = True,
             end_cost: np.ndarray | None = None) -> OPResult:
    """SolveOP(V_opt, {r_i}, D_rem): ILS initialised by GRASP (module docstring).

    ``points`` (N x 2) and ``rewards`` (N,) describe the nodes; ``dist`` (N x N) and
    ``start_dist`` (N,) may pass precomputed Euclidean distances.  Returns indices into them.

    Stopping: ``max_iterations`` ILS rounds, ``patience`` rounds without improvement, or
    ``work_budget`` cost-matrix entries evaluated (a deterministic proxy of CPU time that grows
    like k x n per move, so large instances run fewer rounds); ``time_cap`` [s] is a wall-clock
    safety stop.  GRASP starts beyond the first also respect the work budget.
    ``compiled``: the moves in :mod:`.compiled` (default) or in numpy (the reference; same result).
    ``end_cost`` (N,): the cost of ending the path at each node (default 0: the free end); a
    node whose start + end cost exceeds the budget is never routed.  ``OPResult.length`` stays the
    Euclidean length of the route whatever the costs are.
    """
    if compiled:
        warm_up()                 # once per process, before the wall-clock cap starts
    t0 = time.perf_counter()
    rewards = np.asarray(rewards, dtype=np.float64).ravel()
    points, dist, start_dist = distances(start, points, dist, start_dist)
    if not math.isfinite(budget) or budget < 0:
        raise ValueError(f"OP budget must be a finite number >= 0, got {budget}")
    if rng is None:
        rng = np.random.default_rng(0)
    if end_cost is not None:
        end_cost = np.asarray(end_cost, dtype=np.float64).ravel()
        cand = candidates(rewards, start_dist + end_cost, budget)
    else:
        cand = candidates(rewards, start_dist, budget)
    if cand.size == 0:
        return OPResult(np.zeros(0, dtype=np.int64), 0.0, 0.0, 0, 0)
    # the planner passes only candidates: then the gather would be a copy of the whole matrix
    sub = dist if cand.size == dist.shape[0] else dist[cand][:, cand]
    search = _Search(sub, start_dist[cand], rewards[cand], budget, rng, compiled,
                     None if end_cost is None else end_cost[cand])
    empty = np.array([search.S, search.T], dtype=np.int64)
    total = float(rewards[cand].sum())

    best_seq, best_len = search.local_search(empty, 0.0)
    best_rew = search.reward(best_seq)
    for _ in range(1, grasp_starts):
        if (best_rew >= total - GAIN or search.work > work_budget
                or time.perf_counter() - t0 > time_cap):
            break
        seq, length, _, _ = search.fill(empty, 0.0, rcl_size)
        seq, length = search.local_search(seq, length)
        rew = search.reward(seq)
        if _better(rew, length, best_rew, best_len):
            best_seq, best_len, best_rew = seq, length, rew

    cur_seq, cur_len, cur_rew = best_seq, best_len, best_rew
    strength, stall, it = 1, 0, 0
    while it < max_iterations and stall < patience and best_rew < total - GAIN:
        if best_seq.size <= 2 or search.work > work_budget or time.perf_counter() - t0 > time_cap:
            break
        it += 1
        seq, removed = search.perturb(cur_seq, strength)
        seq, length = search.local_search(seq, search.length(seq), forbid=removed)
        rew = search.reward(seq)
        if rew >= cur_rew - GAIN:
            cur_seq, cur_len, cur_rew = seq, length, rew
        if _better(rew, length, best_rew, best_len):
            improved = rew > best_rew + GAIN
            best_seq, best_len, best_rew = seq, length, rew
            if improved:
                stall, strength = 0, 1
                continue
        stall += 1
        strength = strength % perturb_max + 1
    route = cand[best_seq[1:-1]]
    return OPResult(route, float(rewards[route].sum()), path_length(start, points, route), it,
                    int(cand.size), int(search.work))
