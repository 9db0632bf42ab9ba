"""The local search moves of SolveOP's ILS compiled (numba): 2-opt, relocate, replace, and the descent.

Move for move ``Moves.two_opt``, ``Moves.relocate`` and ``Moves.replace`` of op/moves.py
(:mod:`himos_planning.global_planner.op.compiled` says how "the same" is kept).  :func:`local_search`
is a whole descent (insert, 2-opt, relocate, insert, replace until nothing changes) in one call.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from himos_planning.global_planner.op.compiled.construction import cheapest_edges, fill_greedy
from himos_planning.global_planner.op.compiled.sums import route_length

#: The production compile: cached, numpy's error model, no fastmath (test_kernel_numerics.py).
_JIT = dict(cache=True, error_model="numpy")


@nb.njit(**_JIT)
def two_opt(E, seq, length, overhead):
    """``Moves.two_opt`` (op/moves.py): best-improvement segment reversal while it shortens the path.
    Returns (route, length, moved, work)."""
    k = seq.size - 2
    work = 0
    moved = False
    if k < 2:
        return seq, length, moved, work
    seq = seq.copy()
    el = np.empty(k + 1)
    while True:
        for e in range(k + 1):                      # the route's edges, read once per pass
            el[e] = E[seq[e], seq[e + 1]]
        best, bi, bj = np.inf, -1, -1
        for i in range(k):                          # np.triu_indices(k, 1) order: row-major
            e_i = el[i]
            row_a, row_b = E[seq[i]], E[seq[i + 1]]
            for j in range(i + 1, k):
                d = (row_a[seq[j + 1]] + row_b[seq[j + 2]]) - e_i - el[j + 1]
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
def _drop_and_insert_after(seq, drop, pred, node, tmp, out):
    """out = seq without seq[drop], with ``node`` right after ``pred``: the reference's
    ``del lst[drop]; lst.insert(lst.index(pred) + 1, node)`` (relocate, replace).  ``tmp`` is
    scratch of seq's size; ``out`` (seq's size) may be ``seq`` itself."""
    n = 0
    for q in range(seq.size):
        if q != drop:
            tmp[n] = seq[q]
            n += 1
    pos = 0
    while tmp[pos] != pred:
        pos += 1
    out[:pos + 1] = tmp[:pos + 1]
    out[pos + 1] = node
    out[pos + 2:] = tmp[pos + 1:n]


@nb.njit(**_JIT)
def relocate(E, seq, length, overhead):
    """``Moves.relocate`` (op/moves.py): move single nodes to their best other edge while that
    shortens the path.  Returns (route, length, moved, work)."""
    k = seq.size - 2
    work = 0
    moved = False
    if k < 2:
        return seq, length, moved, work
    seq = seq.copy()
    tmp = np.empty(seq.size, dtype=np.int64)
    el = np.empty(k + 1)
    while True:
        for e in range(k + 1):                      # the route's edges, read once per pass
            el[e] = E[seq[e], seq[e + 1]]
        best, bi, bm = np.inf, -1, -1
        for i in range(k):
            v = seq[i + 1]
            row_v = E[v]
            saving = el[i] + el[i + 1] - E[seq[i], seq[i + 2]]
            for m in range(k + 1):
                if m == i or m == i + 1:            # the edges (prev, v) and (v, next): inf
                    d = np.inf - saving
                else:
                    d = (row_v[seq[m]] + row_v[seq[m + 1]] - el[m]) - saving
                if d < best or bi < 0:
                    best, bi, bm = d, i, m
        work += 2 * k * (k + 1) + overhead
        if best >= -1e-10:
            break
        _drop_and_insert_after(seq, bi + 1, seq[bm], seq[bi + 1], tmp, seq)
        length += best
        moved = True
    return seq, length, moved, work


@nb.njit(**_JIT)
def replace(E, r, seq, length, budget, cand, ins, eps, gain_eps, overhead):
    """``Moves.replace`` (op/moves.py): exchange one routed node for a more rewarding unrouted one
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
    n_e = seq.size - 1
    work = n_e * m + 3 * k * m + overhead          # the insertion-cost matrix of ``useful``, then the pairs
    e_best = np.empty(m, dtype=np.int64)
    c_best = np.empty(m)
    if ins.shape[0] == 0:
        cheapest_edges(E, seq, useful, c_best, e_best)
    else:
        for q in range(m):
            col = keep[q]
            be = 0
            for e in range(1, n_e):
                if ins[e, col] < ins[be, col]:
                    be = e
            e_best[q] = be
            c_best[q] = ins[be, col]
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
    _drop_and_insert_after(seq, bi + 1, seq[e], u, np.empty(seq.size, dtype=np.int64), out)
    return out, True, work


@nb.njit(**_JIT)
def unrouted(n, seq, forbid):
    """``SearchState._unrouted`` (op/problem.py): the nodes 0..n-1 not in seq[1:-1] nor in ``forbid``, ascending."""
    mask = np.ones(n, dtype=np.bool_)
    for q in range(1, seq.size - 1):
        mask[seq[q]] = False
    for q in range(forbid.size):
        mask[forbid[q]] = False
    m = 0
    for j in range(n):
        if mask[j]:
            m += 1
    out = np.empty(m, dtype=np.int64)
    m = 0
    for j in range(n):
        if mask[j]:
            out[m] = j
            m += 1
    return out


@nb.njit(**_JIT)
def local_search(E, r, n, seq, length, budget, forbid, eps, gain_eps, overhead):
    """``_Search.local_search`` (op/ils.py) with the compiled moves, as one call: insert (without
    ``forbid``), then 2-opt, relocate, insert, replace until neither insert nor replace changes
    the route; the same moves in the same order, the same work count, the same lengths (summed
    as numpy sums them).  Returns (route, length, work)."""
    work = 0
    cand = unrouted(n, seq, forbid)
    if cand.size > 0:
        seq, length, _, w = fill_greedy(E, r, seq, length, budget, cand, eps, overhead)
        work += w
    no_forbid = forbid[:0]
    no_ins = np.zeros((0, 0))
    while True:
        if seq.size - 2 >= 2:
            seq, length, _, w = two_opt(E, seq, length, overhead)
            work += w
            seq, length, _, w = relocate(E, seq, length, overhead)
            work += w
        added = False
        cand = unrouted(n, seq, no_forbid)
        if cand.size > 0:
            seq, length, added, w = fill_greedy(E, r, seq, length, budget, cand, eps, overhead)
            work += w
        swapped = False
        if seq.size - 2 >= 1:
            if added:
                cand = unrouted(n, seq, no_forbid)
            if cand.size > 0:
                out, swapped, w = replace(E, r, seq, length, budget, cand, no_ins, eps, gain_eps, overhead)
                work += w
                if swapped:
                    seq = out
                    length = route_length(E, seq)
        if not (added or swapped):
            break
    return seq, route_length(E, seq), work
