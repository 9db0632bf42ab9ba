"""Budgeted orienteering problem, ``SolveOP`` (HIMoS Sec. IV-C, Alg. 1 line 11).

Problem: an **open path** from the vehicle position s (not a node) through distinct nodes,
maximising the sum of node rewards, with Euclidean length <= D_rem.  Nodes with reward <= 0
(visited ones, Eq. 5) can only lengthen a path and are never routed; nodes farther than D_rem
from s cannot be reached and are dropped before the search.

:func:`solve_op` is the Iterated Local Search the paper uses, initialised by randomised greedy
construction (GRASP, Feo & Resende 1995):

* **construction** - repeatedly insert, at its cheapest position, one of the ``rcl_size``
  feasible nodes with the best reward / insertion-cost ratio (uniformly at random; the first
  construction is pure greedy).  Insertion costs of all candidates over all edges are one numpy
  expression; afterwards only the candidates whose best edge was split are re-evaluated, the
  others compare against the two new edges (O(n) per insertion).
* **local search** (to a local optimum): 2-opt (segment reversal, best improvement over the
  full k x k delta matrix), relocate (move one node to its best other edge), insertion of
  unrouted nodes, and swap / replace (exchange a routed node for a more rewarding unrouted one,
  in place or at the unrouted node's best edge) - all evaluated as numpy matrices.
* **perturbation** - drop a random segment, or random scattered nodes (1, 2, .. ``perturb_max``
  nodes, cycling while the search stalls, back to 1 after an improvement), refill without the
  dropped nodes, then local search again; accept when the reward does not decrease.  The best
  solution seen is returned.

The route end is handled with a virtual terminal T whose distance to every node is 0, so the
open path is a path s -> ... -> T and every move is written once for the interior and the end.
(``end_cost`` may give T's edges a cost instead: the last half of a node cost split evenly over a
node's two edges, so that the matrix stays symmetric; ``t_local_mode: dynamics``, time_budget.py.)
All randomness comes from the ``numpy.random.Generator`` passed in, so runs repeat exactly
(as long as the wall-clock cap ``time_cap`` does not bind).

The moves run compiled (:mod:`.op_kernels`, issue 23: ~3x faster per solve); they evaluate the
same entries with the same operations and pick the same moves as the numpy methods of
:class:`_Search`, which stay as the reference (``solve_op(..., compiled=False)``): the result,
the ILS rounds and the work counter are equal (tested).  Compiled, a whole local search is one
call and the GRASP construction runs compiled between its random draws.

The exact solvers for the tests and for small instances are in :mod:`.op_exact`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from himos_planning.global_planner import op_kernels

__all__ = ["OPResult", "solve_op", "path_length"]

_EPS = 1e-9          # length tolerance [m]: a route may exceed the budget by rounding only
_GAIN = 1e-12        # minimum reward / length improvement that counts
#: effort charged per move evaluation on top of its matrix entries: the numpy call overhead of
#: one evaluation (~0.1 ms) at the ~200 M entries/s this code reaches on large matrices
_OVERHEAD = 20_000
_NO_INS = np.zeros((0, 0))
_NO_FORBID = np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class OPResult:
    """A route as indices into the node arrays given to the solver, in visiting order."""

    route: np.ndarray
    reward: float
    length: float
    iterations: int = 0
    n_candidates: int = 0
    work: int = 0


def path_length(start: np.ndarray, points: np.ndarray, route) -> float:
    """Euclidean length of the open path start -> points[route[0]] -> ... -> points[route[-1]]."""
    route = np.asarray(route, dtype=np.int64)
    if route.size == 0:
        return 0.0
    pts = np.vstack([np.asarray(start, dtype=np.float64).reshape(1, 2), np.asarray(points)[route]])
    return float(np.sqrt((np.diff(pts, axis=0) ** 2).sum(axis=1)).sum())


def _distances(start, points, dist, start_dist):
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    start = np.asarray(start, dtype=np.float64).reshape(2)
    if start_dist is None:
        start_dist = np.hypot(points[:, 0] - start[0], points[:, 1] - start[1])
    if dist is None:
        dist = cdist(points, points)
    return points, np.asarray(dist, dtype=np.float64), np.asarray(start_dist, dtype=np.float64)


def _candidates(rewards: np.ndarray, start_dist: np.ndarray, budget: float) -> np.ndarray:
    return np.flatnonzero((rewards > 0.0) & (start_dist <= budget + _EPS))


class _Search:
    """State of one ILS run over n candidate nodes (local indices 0..n-1, S = n, T = n + 1)."""

    def __init__(self, dist: np.ndarray, start_dist: np.ndarray, rewards: np.ndarray, budget: float,
                 rng: np.random.Generator, compiled: bool = True, end_cost: np.ndarray | None = None):
        n = rewards.shape[0]
        self.n = n
        self.S, self.T = n, n + 1
        e = np.zeros((n + 2, n + 2))
        e[:n, :n] = dist
        e[n, :n] = start_dist
        e[:n, n] = start_dist
        if end_cost is not None:                 # symmetric, like S: every move reads E[x, T] and E[T, x]
            e[n + 1, :n] = end_cost
            e[:n, n + 1] = end_cost
        self.E = e                               # else row / column T stay 0: the free path end
        self.r = np.concatenate([rewards, [0.0, 0.0]])
        self.budget = float(budget)
        self.rng = rng
        self.work = 0          # matrix entries evaluated (deterministic effort counter)
        self._triu: dict[int, tuple] = {}
        # the moves compiled (op_kernels: the same moves, bit for bit) or in numpy (the reference)
        self.compiled = compiled

    # -- helpers -------------------------------------------------------------------------
    def length(self, seq: np.ndarray) -> float:
        if self.compiled:          # the same sum, numpy's pairwise order (op_kernels.pairwise_sum)
            return op_kernels.route_length(self.E, seq)
        return float(self.E[seq[:-1], seq[1:]].sum())

    def reward(self, seq: np.ndarray) -> float:
        if self.compiled:
            return op_kernels.route_reward(self.r, seq)
        return float(self.r[seq].sum())

    def _unrouted(self, seq: np.ndarray, forbid: np.ndarray | None = None) -> np.ndarray:
        mask = np.ones(self.n, dtype=bool)
        mask[seq[1:-1]] = False
        if forbid is not None:
            mask[forbid] = False
        return np.flatnonzero(mask)

    def _insertion_costs(self, seq: np.ndarray, cand: np.ndarray) -> np.ndarray:
        """(k + 1) x m: cost of inserting cand[j] into edge (seq[e], seq[e + 1])."""
        E = self.E
        a, b = seq[:-1], seq[1:]
        return E[a][:, cand] + E[b][:, cand] - E[a, b][:, None]

    # -- construction / insertion --------------------------------------------------------
    def fill(self, seq: np.ndarray, length: float, rcl: int = 1,
             forbid: np.ndarray | None = None) -> tuple[np.ndarray, float, bool, tuple | None]:
        """Insert feasible nodes by best reward / insertion-cost ratio until none fits.

        Every candidate keeps its cheapest known edge (``best_c``, identified by its
        predecessor ``best_pred``) and a lower bound ``lb`` on the cost over the edges not
        evaluated since (inf when ``best_c`` is exact).  Inserting x into (a, b) evaluates the
        two new edges for everyone (O(n)); a candidate whose best edge was (a, b) keeps its old
        cost as the bound.  Candidates are re-evaluated over the whole route only when the bound
        says they might still fit the remaining slack, so far-away nodes cost nothing.
        """
        cand = self._unrouted(seq, forbid)
        if cand.size == 0:
            return seq, length, False, None
        if self.compiled and rcl == 1:
            seq, length, inserted, work = op_kernels.fill_greedy(
                self.E, self.r, seq, length, self.budget, cand, _EPS, _OVERHEAD)
            self.work += work
            # unchanged route: replace may reuse the unrouted set (it evaluates the costs itself)
            return seq, length, inserted, ((cand, None) if not inserted and forbid is None else None)
        if self.compiled:
            return self._fill_rcl(seq, length, rcl, cand, forbid)
        E, r = self.E, self.r
        cost = self._insertion_costs(seq, cand)
        self.work += cost.size + _OVERHEAD
        # when nothing gets inserted the route is unchanged and ``replace`` can reuse ``cost``
        cache = (cand, cost) if forbid is None else None
        cols = np.arange(cand.size)
        best_e = cost.argmin(axis=0)
        best_c = cost[best_e, cols]
        best_pred = seq[best_e]
        lb = np.full(cand.size, np.inf)
        alive = np.ones(cand.size, dtype=bool)
        rc = r[cand]
        seq_list = seq.tolist()
        inserted = False
        while True:
            slack = self.budget - length + _EPS
            unsure = alive & (best_c > lb) & (lb <= slack)
            if unsure.any():
                u_idx = np.flatnonzero(unsure)
                cur = np.asarray(seq_list, dtype=np.int64)
                sc = self._insertion_costs(cur, cand[u_idx])
                self.work += sc.size + _OVERHEAD
                be = sc.argmin(axis=0)
                best_c[u_idx] = sc[be, np.arange(u_idx.size)]
                best_pred[u_idx] = cur[be]
                lb[u_idx] = np.inf
            idx = np.flatnonzero(alive & (best_c <= slack))
            if idx.size == 0:
                break
            cache = None
            ratio = rc[idx] / (np.maximum(best_c[idx], 0.0) + 1e-6)
            if rcl > 1 and idx.size > 1:
                top = (np.argsort(-ratio, kind="stable")[:rcl] if idx.size <= 4 * rcl
                       else np.argpartition(-ratio, rcl - 1)[:rcl])
                top = np.sort(top)
                j = int(idx[top[self.rng.integers(top.size)]])
            else:
                j = int(idx[int(np.argmax(ratio))])
            x, a = int(cand[j]), int(best_pred[j])
            pos = seq_list.index(a)
            b = seq_list[pos + 1]
            seq_list.insert(pos + 1, x)
            length += float(best_c[j])
            alive[j] = False
            inserted = True
            if not alive.any():
                break
            # edges (a, b) -> (a, x), (x, b)
            c1 = E[a, cand] + E[x, cand] - E[a, x]
            c2 = E[x, cand] + E[b, cand] - E[x, b]
            split = best_pred == a
            lb = np.where(split, np.minimum(lb, best_c), lb)
            best_c = np.where(split, np.inf, best_c)
            take1 = c1 < best_c
            best_c = np.where(take1, c1, best_c)
            best_pred = np.where(take1, a, best_pred)
            take2 = c2 < best_c
            best_c = np.where(take2, c2, best_c)
            best_pred = np.where(take2, x, best_pred)
        return np.asarray(seq_list, dtype=np.int64), length, inserted, cache

    def _fill_rcl(self, seq, length, rcl, cand, forbid):
        """``fill`` with a restricted candidate list (rcl > 1), compiled: op_kernels.fill_step runs
        the numpy loop below between random draws; the list and the draw stay here, the same
        numpy expressions on the same ratios, so the same node is drawn from the same stream."""
        best_c, best_pred, lb, alive, route, state = op_kernels.fill_start(self.E, seq, length, cand, _OVERHEAD)
        idx = np.empty(cand.size, dtype=np.int64)
        ratio = np.empty(cand.size)
        pick = -1
        while True:
            count, length = op_kernels.fill_step(self.E, self.r, cand, best_c, best_pred, lb, alive, route, state,
                                                 length, self.budget, _EPS, _OVERHEAD, pick, rcl, idx, ratio)
            if count == 0:
                break
            rt = ratio[:count]
            top = (np.argsort(-rt, kind="stable")[:rcl] if count <= 4 * rcl
                   else np.argpartition(-rt, rcl - 1)[:rcl])
            top = np.sort(top)
            pick = int(idx[top[self.rng.integers(top.size)]])
        n = int(state[0])
        inserted = n > seq.size
        self.work += int(state[2])
        return route[:n].copy(), length, inserted, ((cand, None) if not inserted and forbid is None else None)

    # -- length-reducing moves -------------------------------------------------------------
    def _pairs_ij(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(i, j) of the 2-opt moves 0 <= i < j < k (np.triu_indices(k, 1)), kept per k: building
        them cost more than evaluating the moves."""
        if k not in self._triu:
            self._triu[k] = np.triu_indices(k, 1)
        return self._triu[k]

    def two_opt(self, seq: np.ndarray, length: float) -> tuple[np.ndarray, float, bool]:
        """Best-improvement 2-opt on the open path (reversal of seq[i..j], 1 <= i < j <= k)."""
        E = self.E
        moved = False
        k = seq.size - 2
        if k < 2:
            return seq, length, False
        if self.compiled:
            seq, length, moved, work = op_kernels.two_opt(E, seq, length, _OVERHEAD)
            self.work += work
            return seq, length, moved
        iu0, iu1 = self._pairs_ij(k)
        while True:
            el = E[seq[:-1], seq[1:]]                              # k + 1 edges
            # E[seq[i-1], seq[j]] + E[seq[i], seq[j+1]] over i < j: the upper triangle of the
            # k x k matrices of the full evaluation, gathered directly (the same sums)
            a, b = seq[iu0], seq[iu1 + 1]
            delta = (E[a, b] + E[seq[iu0 + 1], seq[iu1 + 2]]) - el[iu0] - el[iu1 + 1]
            self.work += 2 * k * k + _OVERHEAD                     # the full evaluation's count
            best = int(np.argmin(delta))
            if delta[best] >= -1e-10:
                break
            i, j = iu0[best] + 1, iu1[best] + 1
            seq = seq.copy()
            seq[i:j + 1] = seq[i:j + 1][::-1]
            length += float(delta[best])
            moved = True
        return seq, length, moved

    def relocate(self, seq: np.ndarray, length: float) -> tuple[np.ndarray, float, bool]:
        """Move single nodes to their best other edge while that shortens the path."""
        E = self.E
        moved = False
        k = seq.size - 2
        if k < 2:
            return seq, length, False
        if self.compiled:
            seq, length, moved, work = op_kernels.relocate(E, seq, length, _OVERHEAD)
            self.work += work
            return seq, length, moved
        ar = np.arange(k)
        while True:
            v = seq[1:k + 1]
            el = E[seq[:-1], seq[1:]]
            saving = el[0:k] + el[1:k + 1] - E[seq[0:k], seq[2:k + 2]]
            ev = E[v]
            cost = ev[:, seq[:-1]] + ev[:, seq[1:]] - el[None, :]   # k x (k + 1)
            self.work += 2 * cost.size + _OVERHEAD
            cost[ar, ar] = np.inf          # edge (prev, v)
            cost[ar, ar + 1] = np.inf      # edge (v, next)
            delta = cost - saving[:, None]
            flat = int(np.argmin(delta))
            i, m = divmod(flat, k + 1)
            if delta[i, m] >= -1e-10:
                break
            node = int(v[i])
            lst = seq.tolist()
            pred = lst[m]
            del lst[i + 1]
            lst.insert(lst.index(pred) + 1, node)
            seq = np.asarray(lst, dtype=np.int64)
            length += float(delta[i, m])
            moved = True
        return seq, length, moved

    # -- reward-increasing exchange ----------------------------------------------------------
    def replace(self, seq: np.ndarray, length: float, cache: tuple | None = None) -> tuple[np.ndarray, float, bool]:
        """Exchange one routed node v for a more rewarding unrouted node u (best gain, feasible).

        u goes either at its cheapest edge of the route (exact when that edge is not adjacent
        to v: length change = insertion cost of u - removal saving of v) or in v's place
        (prev -> u -> next), evaluated exactly for the pairs whose cheapest edge touches v.
        ``cache`` = (unrouted ids, their insertion-cost matrix) on this very route, from ``fill``.
        """
        k = seq.size - 2
        if k < 1:
            return seq, length, False
        cand, ins = cache if cache is not None else (self._unrouted(seq), None)
        if cand.size == 0:
            return seq, length, False
        if self.compiled:
            seq, swapped, work = op_kernels.replace(self.E, self.r, seq, length, self.budget, cand,
                                                    _NO_INS if ins is None else ins, _EPS, _GAIN, _OVERHEAD)
            self.work += work
            return (seq, self.length(seq), True) if swapped else (seq, length, False)
        E, r = self.E, self.r
        v = seq[1:k + 1]
        rv, ru = r[v], r[cand]
        useful = ru > rv.min() + _GAIN
        if not useful.any():
            return seq, length, False
        cand, ru = cand[useful], ru[useful]
        m = cand.size
        if ins is None:
            ins = self._insertion_costs(seq, cand)                              # (k + 1) x m
        else:
            ins = ins[:, useful]
        gain = ru[None, :] - rv[:, None]                                        # k x m
        el = E[seq[:-1], seq[1:]]
        saving = el[0:k] + el[1:k + 1] - E[seq[0:k], seq[2:k + 2]]              # removal of v
        self.work += ins.size + 3 * gain.size + _OVERHEAD
        e_best = ins.argmin(axis=0)
        c_best = ins[e_best, np.arange(m)]
        dlen = c_best[None, :] - saving[:, None]                                # elsewhere
        # pairs whose cheapest edge is adjacent to v (edge i or i + 1 for v at seq[i + 1])
        cols = np.arange(m)
        adj_i = np.concatenate([e_best, e_best - 1])                            # v positions
        adj_u = np.concatenate([cols, cols])
        keep = (adj_i >= 0) & (adj_i < k)
        adj_i, adj_u = adj_i[keep], adj_u[keep]
        inplace = (E[seq[adj_i], cand[adj_u]] + E[seq[adj_i + 2], cand[adj_u]]
                   - el[adj_i] - el[adj_i + 1])
        dlen[adj_i, adj_u] = inplace
        feasible = (length + dlen <= self.budget + _EPS) & (gain > _GAIN)
        if not feasible.any():
            return seq, length, False
        score = np.where(feasible, gain, -np.inf)
        top = score.max()
        ties = feasible & (score >= top - _GAIN)
        flat = int(np.argmin(np.where(ties, dlen, np.inf)))
        i, j = divmod(flat, m)
        u = int(cand[j])
        lst = seq.tolist()
        e = int(e_best[j])
        if e == i or e == i + 1:
            lst[i + 1] = u
        else:
            pred = int(seq[e])
            del lst[i + 1]
            lst.insert(lst.index(pred) + 1, u)
        seq = np.asarray(lst, dtype=np.int64)
        return seq, self.length(seq), True

    # -- ILS -------------------------------------------------------------------------------
    def local_search(self, seq: np.ndarray, length: float, forbid: np.ndarray | None = None):
        """Insert (without ``forbid``), then 2-opt, relocate, insert, replace to a local optimum."""
        if self.compiled:          # the loop below in one compiled call (op_kernels.local_search)
            seq, length, work = op_kernels.local_search(self.E, self.r, self.n, seq, length, self.budget,
                                                        _NO_FORBID if forbid is None else forbid, _EPS, _GAIN,
                                                        _OVERHEAD)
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
    return r1 > r2 + _GAIN or (abs(r1 - r2) <= _GAIN and l1 < l2 - 1e-10)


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
    ``compiled``: the moves in op_kernels (default) or in numpy (the reference; same result).
    ``end_cost`` (N,): the cost of ending the path at each node (default 0: the free end); a
    node whose start + end cost exceeds the budget is never routed.  ``OPResult.length`` stays the
    Euclidean length of the route whatever the costs are.
    """
    if compiled:
        op_kernels.warm_up()      # once per process, before the wall-clock cap starts
    t0 = time.perf_counter()
    rewards = np.asarray(rewards, dtype=np.float64).ravel()
    points, dist, start_dist = _distances(start, points, dist, start_dist)
    if not math.isfinite(budget) or budget < 0:
        raise ValueError(f"OP budget must be a finite number >= 0, got {budget}")
    if rng is None:
        rng = np.random.default_rng(0)
    if end_cost is not None:
        end_cost = np.asarray(end_cost, dtype=np.float64).ravel()
        cand = _candidates(rewards, start_dist + end_cost, budget)
    else:
        cand = _candidates(rewards, start_dist, budget)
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
        if (best_rew >= total - _GAIN or search.work > work_budget
                or time.perf_counter() - t0 > time_cap):
            break
        seq, length, _, _ = search.fill(empty, 0.0, rcl_size)
        seq, length = search.local_search(seq, length)
        rew = search.reward(seq)
        if _better(rew, length, best_rew, best_len):
            best_seq, best_len, best_rew = seq, length, rew

    cur_seq, cur_len, cur_rew = best_seq, best_len, best_rew
    strength, stall, it = 1, 0, 0
    while it < max_iterations and stall < patience and best_rew < total - _GAIN:
        if best_seq.size <= 2 or search.work > work_budget or time.perf_counter() - t0 > time_cap:
            break
        it += 1
        seq, removed = search.perturb(cur_seq, strength)
        seq, length = search.local_search(seq, search.length(seq), forbid=removed)
        rew = search.reward(seq)
        if rew >= cur_rew - _GAIN:
            cur_seq, cur_len, cur_rew = seq, length, rew
        if _better(rew, length, best_rew, best_len):
            improved = rew > best_rew + _GAIN
            best_seq, best_len, best_rew = seq, length, rew
            if improved:
                stall, strength = 0, 1
                continue
        stall += 1
        strength = strength % perturb_max + 1
    route = cand[best_seq[1:-1]]
    return OPResult(route, float(rewards[route].sum()), path_length(start, points, route), it,
                    int(cand.size), int(search.work))
