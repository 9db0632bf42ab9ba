"""Compiled moves of the orienteering ILS (numba), move for move the numpy search of op_solver.py.

A SolveOP call (Sec. IV-C) runs ~600 move evaluations of a few thousand matrix entries each, and
in numpy each evaluation is tens of array operations whose call overhead outweighs the
arithmetic (the solver's own work counter charges 20 000 entries of overhead per evaluation).
Here the greedy insertion, 2-opt, relocate and replace moves are one loop each.

**The same search.**  Every move evaluates the same cost entries with the same floating-point
operations in the same order as the numpy expressions ((a + b) - c, never fused: numba does not
contract without fastmath), picks the same move (argmin / argmax: the first extremum in row-major
order, as numpy's), changes the route the same way and adds the same count to the work counter,
so the ILS takes the same path and stops at the same point.  What stays in numpy: the random
draws (perturbation, the GRASP restricted candidate list) and route lengths summed over the whole
route (numpy sums pairwise, a loop sequentially; the last bits would differ).
"""
from __future__ import annotations

import numba as nb
import numpy as np

_JIT = dict(cache=True, error_model="numpy")


@nb.njit(**_JIT)
def insertion_costs(E, seq, cand):
    """(k + 1) x m: E[seq[e], c] + E[seq[e + 1], c] - E[seq[e], seq[e + 1]] (op_solver._insertion_costs)."""
    n_e, m = seq.size - 1, cand.size
    out = np.empty((n_e, m))
    for e in range(n_e):
        a, b = seq[e], seq[e + 1]
        ab = E[a, b]
        for j in range(m):
            c = cand[j]
            out[e, j] = E[a, c] + E[b, c] - ab
    return out


@nb.njit(**_JIT)
def _insert_after(route, n, a, x):
    """Insert node x after the first a in route[:n] (list.index + list.insert); returns (n + 1, b)."""
    pos = 0
    while route[pos] != a:
        pos += 1
    b = route[pos + 1]
    for q in range(n, pos + 1, -1):
        route[q] = route[q - 1]
    route[pos + 1] = x
    return n + 1, b


@nb.njit(**_JIT)
def fill_greedy(E, r, seq, length, budget, cand, eps, overhead):
    """op_solver._Search.fill with rcl = 1: insert the best reward / insertion-cost ratio until
    none fits.  Returns (route, length, inserted, work, the first cost matrix, whether it is still
    the route's: nothing was inserted)."""
    m = cand.size
    work = 0
    cost = insertion_costs(E, seq, cand)
    work += cost.size + overhead
    n_e = seq.size - 1
    best_c = np.empty(m)
    best_pred = np.empty(m, dtype=np.int64)
    for j in range(m):
        be = 0
        for e in range(1, n_e):
            if cost[e, j] < cost[be, j]:
                be = e
        best_c[j] = cost[be, j]
        best_pred[j] = seq[be]
    lb = np.full(m, np.inf)
    alive = np.ones(m, dtype=np.bool_)
    n_alive = m
    route = np.empty(seq.size + m, dtype=np.int64)
    route[:seq.size] = seq
    n = seq.size
    inserted = False
    unsure = np.empty(m, dtype=np.int64)
    while True:
        slack = budget - length + eps
        n_u = 0
        for j in range(m):
            if alive[j] and best_c[j] > lb[j] and lb[j] <= slack:
                unsure[n_u] = j
                n_u += 1
        if n_u > 0:
            cur = route[:n]
            sc = insertion_costs(E, cur, cand[unsure[:n_u]])
            work += sc.size + overhead
            for q in range(n_u):
                be = 0
                for e in range(1, n - 1):
                    if sc[e, q] < sc[be, q]:
                        be = e
                j = unsure[q]
                best_c[j] = sc[be, q]
                best_pred[j] = cur[be]
                lb[j] = np.inf
        # the best ratio among the feasible (np.argmax: the first maximum)
        jbest = -1
        rbest = 0.0
        for j in range(m):
            if alive[j] and best_c[j] <= slack:
                ratio = r[cand[j]] / (max(best_c[j], 0.0) + 1e-6)
                if jbest < 0 or ratio > rbest:
                    jbest, rbest = j, ratio
        if jbest < 0:
            break
        x, a = cand[jbest], best_pred[jbest]
        n, b = _insert_after(route, n, a, x)
        length += best_c[jbest]
        alive[jbest] = False
        n_alive -= 1
        inserted = True
        if n_alive == 0:
            break
        # edges (a, b) -> (a, x), (x, b)
        e_ax, e_xb = E[a, x], E[x, b]
        for j in range(m):
            c = cand[j]
            c1 = E[a, c] + E[x, c] - e_ax
            c2 = E[x, c] + E[b, c] - e_xb
            bc = best_c[j]
            if best_pred[j] == a:
                lb[j] = min(lb[j], bc)
                bc = np.inf
            if c1 < bc:
                bc = c1
                best_pred[j] = a
            if c2 < bc:
                bc = c2
                best_pred[j] = x
            best_c[j] = bc
    return route[:n].copy(), length, inserted, work, cost, not inserted


@nb.njit(**_JIT)
def two_opt(E, seq, length, overhead):
    """op_solver._Search.two_opt: best-improvement segment reversal while it shortens the path.
    Returns (route, length, moved, work)."""
    k = seq.size - 2
    work = 0
    moved = False
    if k < 2:
        return seq, length, moved, work
    seq = seq.copy()
    while True:
        best, bi, bj = np.inf, -1, -1
        for i in range(k):                          # np.triu_indices(k, 1) order: row-major
            e_i = E[seq[i], seq[i + 1]]
            for j in range(i + 1, k):
                d = (E[seq[i], seq[j + 1]] + E[seq[i + 1], seq[j + 2]]) - e_i - E[seq[j + 1], seq[j + 2]]
                if d < best:
                    best, bi, bj = d, i, j
        work += 2 * k * k + overhead
        if best >= -1e-10:
            break
        lo, hi = bi + 1, bj + 1
        while lo < hi:
            seq[lo], seq[hi] = seq[hi], seq[lo]
            lo += 1
            hi -= 1
        length += best
        moved = True
    return seq, length, moved, work


@nb.njit(**_JIT)
def relocate(E, seq, length, overhead):
    """op_solver._Search.relocate: move single nodes to their best other edge while that
    shortens the path.  Returns (route, length, moved, work)."""
    k = seq.size - 2
    work = 0
    moved = False
    if k < 2:
        return seq, length, moved, work
    seq = seq.copy()
    tmp = np.empty(seq.size, dtype=np.int64)
    while True:
        best, bi, bm = np.inf, -1, -1
        for i in range(k):
            v = seq[i + 1]
            saving = E[seq[i], seq[i + 1]] + E[seq[i + 1], seq[i + 2]] - E[seq[i], seq[i + 2]]
            for m in range(k + 1):
                if m == i or m == i + 1:            # the edges (prev, v) and (v, next): inf
                    d = np.inf - saving
                else:
                    d = (E[v, seq[m]] + E[v, seq[m + 1]] - E[seq[m], seq[m + 1]]) - saving
                if d < best or bi < 0:
                    best, bi, bm = d, i, m
        work += 2 * k * (k + 1) + overhead
        if best >= -1e-10:
            break
        node, pred = seq[bi + 1], seq[bm]
        # del lst[i + 1]; lst.insert(lst.index(pred) + 1, node)
        n = 0
        for q in range(seq.size):
            if q != bi + 1:
                tmp[n] = seq[q]
                n += 1
        pos = 0
        while tmp[pos] != pred:
            pos += 1
        seq[:pos + 1] = tmp[:pos + 1]
        seq[pos + 1] = node
        seq[pos + 2:] = tmp[pos + 1:n]
        length += best
        moved = True
    return seq, length, moved, work


@nb.njit(**_JIT)
def replace(E, r, seq, length, budget, cand, ins, eps, gain_eps, overhead):
    """op_solver._Search.replace: exchange one routed node for a more rewarding unrouted one
    (best gain, then shortest), ``ins`` = the insertion costs of ``cand`` on this route or an
    empty matrix.  Returns (route, swapped, work); the caller sums the new route's length."""
    k = seq.size - 2
    if k < 1 or cand.size == 0:
        return seq, False, 0
    rv_min = np.inf
    for i in range(k):
        rv_min = min(rv_min, r[seq[i + 1]])
    n_all = cand.size
    keep = np.empty(n_all, dtype=np.int64)
    m = 0
    for j in range(n_all):
        if r[cand[j]] > rv_min + gain_eps:
            keep[m] = j
            m += 1
    if m == 0:
        return seq, False, 0
    useful = cand[keep[:m]]
    if ins.shape[0] == 0:
        cost = insertion_costs(E, seq, useful)
    else:
        cost = np.empty((ins.shape[0], m))
        for e in range(ins.shape[0]):
            for q in range(m):
                cost[e, q] = ins[e, keep[q]]
    n_e = cost.shape[0]
    work = cost.size + 3 * k * m + overhead
    e_best = np.empty(m, dtype=np.int64)
    c_best = np.empty(m)
    for q in range(m):
        be = 0
        for e in range(1, n_e):
            if cost[e, q] < cost[be, q]:
                be = e
        e_best[q] = be
        c_best[q] = cost[be, q]
    el = np.empty(k + 1)
    for e in range(k + 1):
        el[e] = E[seq[e], seq[e + 1]]
    # best gain (then shortest) over the feasible pairs (routed v at seq[i + 1], unrouted u)
    top = -np.inf
    dlen = np.empty((k, m))
    feas = np.zeros((k, m), dtype=np.bool_)
    for i in range(k):
        saving = el[i] + el[i + 1] - E[seq[i], seq[i + 2]]
        rv = r[seq[i + 1]]
        for q in range(m):
            u = useful[q]
            eb = e_best[q]
            if eb == i or eb == i + 1:              # u's cheapest edge touches v: u in v's place
                d = E[seq[i], u] + E[seq[i + 2], u] - el[i] - el[i + 1]
            else:
                d = c_best[q] - saving
            dlen[i, q] = d
            g = r[u] - rv
            if length + d <= budget + eps and g > gain_eps:
                feas[i, q] = True
                if g > top:
                    top = g
    if top == -np.inf:
        return seq, False, work
    bi, bq, bd = -1, -1, np.inf
    for i in range(k):
        rv = r[seq[i + 1]]
        for q in range(m):
            if feas[i, q] and (r[useful[q]] - rv) >= top - gain_eps:
                if bi < 0 or dlen[i, q] < bd:
                    bi, bq, bd = i, q, dlen[i, q]
    u = useful[bq]
    e = e_best[bq]
    out = seq.copy()
    if e == bi or e == bi + 1:
        out[bi + 1] = u
        return out, True, work
    pred = seq[e]
    n = 0
    tmp = np.empty(seq.size, dtype=np.int64)
    for q in range(seq.size):
        if q != bi + 1:
            tmp[n] = seq[q]
            n += 1
    pos = 0
    while tmp[pos] != pred:
        pos += 1
    out[:pos + 1] = tmp[:pos + 1]
    out[pos + 1] = u
    out[pos + 2:] = tmp[pos + 1:n]
    return out, True, work


_WARM = False


def warm_up() -> None:
    """Compile the moves, or load them from numba's cache, once per process on a tiny instance,
    before a solve starts its wall-clock safety cap (op_solver.solve_op; loading takes ~0.2 s)."""
    global _WARM
    if _WARM:
        return
    E = np.array([[0.0, 1.0, 1.0, 0.0], [1.0, 0.0, 1.0, 0.0], [1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    r = np.array([1.0, 2.0, 0.0, 0.0])
    seq, cand = np.array([2, 0, 1, 3], dtype=np.int64), np.array([0, 1], dtype=np.int64)
    insertion_costs(E, seq, cand)
    fill_greedy(E, r, np.array([2, 3], dtype=np.int64), 0.0, 5.0, cand, 1e-9, 1)
    two_opt(E, seq, 2.0, 1)
    relocate(E, seq, 2.0, 1)
    replace(E, r, seq, 2.0, 5.0, cand[:0], np.zeros((0, 0)), 1e-9, 1e-12, 1)
    replace(E, r, seq, 2.0, 5.0, cand, np.zeros((0, 0)), 1e-9, 1e-12, 1)
    _WARM = True
