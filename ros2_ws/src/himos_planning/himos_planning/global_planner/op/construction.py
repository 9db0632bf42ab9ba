"""GRASP construction of SolveOP's ILS (HIMoS Sec. IV-C; Feo & Resende 1995): insertion by ratio.

**Construction** - repeatedly insert, at its cheapest position, one of the ``rcl_size``
feasible nodes with the best reward / insertion-cost ratio (uniformly at random; the first
construction is pure greedy).  Insertion costs of all candidates over all edges are one numpy
expression; afterwards only the candidates whose best edge was split are re-evaluated, the
others compare against the two new edges (O(n) per insertion).

:meth:`Construction.fill` is the numpy reference; with ``compiled`` the same insertion runs in
:mod:`.compiled.construction` (the restricted candidate list and its random draw stay in numpy,
between compiled steps: :meth:`Construction._fill_rcl`).
"""
from __future__ import annotations

import numpy as np

from himos_planning.global_planner.op.compiled import construction as kernels
from himos_planning.global_planner.op.problem import EPS, OVERHEAD, SearchState


class Construction(SearchState):
    """The construction stage of the ILS search state: insert unrouted nodes while any fits."""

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
            seq, length, inserted, work = kernels.fill_greedy(
                self.E, self.r, seq, length, self.budget, cand, EPS, OVERHEAD)
            self.work += work
            # unchanged route: replace may reuse the unrouted set (it evaluates the costs itself)
            return seq, length, inserted, ((cand, None) if not inserted and forbid is None else None)
        if self.compiled:
            return self._fill_rcl(seq, length, rcl, cand, forbid)
        E, r = self.E, self.r
        cost = self._insertion_costs(seq, cand)
        self.work += cost.size + OVERHEAD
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
            slack = self.budget - length + EPS
            unsure = alive & (best_c > lb) & (lb <= slack)
            if unsure.any():
                u_idx = np.flatnonzero(unsure)
                cur = np.asarray(seq_list, dtype=np.int64)
                sc = self._insertion_costs(cur, cand[u_idx])
                self.work += sc.size + OVERHEAD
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
        """``fill`` with a restricted candidate list (rcl > 1), compiled: kernels.fill_step runs
        the numpy loop below between random draws; the list and the draw stay here, the same
        numpy expressions on the same ratios, so the same node is drawn from the same stream."""
        best_c, best_pred, lb, alive, route, state = kernels.fill_start(self.E, seq, length, cand, OVERHEAD)
        idx = np.empty(cand.size, dtype=np.int64)
        ratio = np.empty(cand.size)
        pick = -1
        while True:
            count, length = kernels.fill_step(self.E, self.r, cand, best_c, best_pred, lb, alive, route, state,
                                              length, self.budget, EPS, OVERHEAD, pick, rcl, idx, ratio)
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
