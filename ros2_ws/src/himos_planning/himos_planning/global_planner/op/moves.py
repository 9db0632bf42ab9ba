"""The local search moves of SolveOP's ILS (HIMoS Sec. IV-C): 2-opt, relocate, replace.

**Local search** (to a local optimum): 2-opt (segment reversal, best improvement over the
full k x k delta matrix), relocate (move one node to its best other edge), insertion of
unrouted nodes, and swap / replace (exchange a routed node for a more rewarding unrouted one,
in place or at the unrouted node's best edge) - all evaluated as numpy matrices.

Insertion of unrouted nodes is the construction's (:mod:`.construction`).  Each method here is the
numpy reference; with ``compiled`` the same move runs in :mod:`.compiled.moves`.
"""
from __future__ import annotations

import numpy as np

from himos_planning.global_planner.op.compiled import moves as kernels
from himos_planning.global_planner.op.problem import EPS, GAIN, OVERHEAD, SearchState

_NO_INS = np.zeros((0, 0))


class Moves(SearchState):
    """The length-reducing moves (2-opt, relocate) and the reward-increasing exchange (replace)."""

    def _pairs_ij(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(i, j) of the 2-opt moves 0 <= i < j < k (np.triu_indices(k, 1)), kept per k: building
        them cost more than evaluating the moves."""
        if k not in self._triu:
            self._triu[k] = np.triu_indices(k, 1)
        return self._triu[k]

    def _run_compiled(self, kernel, seq: np.ndarray, length: float) -> tuple[np.ndarray, float, bool]:
        """A length-reducing move in its compiled twin (``kernels.two_opt``, ``kernels.relocate``),
        its work counted as the numpy move counts it."""
        seq, length, moved, work = kernel(self.E, seq, length, OVERHEAD)
        self.work += work
        return seq, length, moved

    def two_opt(self, seq: np.ndarray, length: float) -> tuple[np.ndarray, float, bool]:
        """Best-improvement 2-opt on the open path (reversal of seq[i..j], 1 <= i < j <= k)."""
        E = self.E
        moved = False
        k = seq.size - 2
        if k < 2:
            return seq, length, False
        if self.compiled:
            return self._run_compiled(kernels.two_opt, seq, length)
        iu0, iu1 = self._pairs_ij(k)
        while True:
            el = E[seq[:-1], seq[1:]]                              # k + 1 edges
            # E[seq[i-1], seq[j]] + E[seq[i], seq[j+1]] over i < j: the upper triangle of the
            # k x k matrices of the full evaluation, gathered directly (the same sums)
            a, b = seq[iu0], seq[iu1 + 1]
            delta = (E[a, b] + E[seq[iu0 + 1], seq[iu1 + 2]]) - el[iu0] - el[iu1 + 1]
            self.work += 2 * k * k + OVERHEAD                     # the full evaluation's count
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
            return self._run_compiled(kernels.relocate, seq, length)
        ar = np.arange(k)
        while True:
            v = seq[1:k + 1]
            el = E[seq[:-1], seq[1:]]
            saving = el[0:k] + el[1:k + 1] - E[seq[0:k], seq[2:k + 2]]
            ev = E[v]
            cost = ev[:, seq[:-1]] + ev[:, seq[1:]] - el[None, :]   # k x (k + 1)
            self.work += 2 * cost.size + OVERHEAD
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
            seq, swapped, work = kernels.replace(self.E, self.r, seq, length, self.budget, cand,
                                                 _NO_INS if ins is None else ins, EPS, GAIN, OVERHEAD)
            self.work += work
            return (seq, self.length(seq), True) if swapped else (seq, length, False)
        E, r = self.E, self.r
        v = seq[1:k + 1]
        rv, ru = r[v], r[cand]
        useful = ru > rv.min() + GAIN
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
        self.work += ins.size + 3 * gain.size + OVERHEAD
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
        feasible = (length + dlen <= self.budget + EPS) & (gain > GAIN)
        if not feasible.any():
            return seq, length, False
        score = np.where(feasible, gain, -np.inf)
        top = score.max()
        ties = feasible & (score >= top - GAIN)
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
