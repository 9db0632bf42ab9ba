"""Compiled moves of the orienteering ILS (numba), move for move the numpy search of op_solver.py.

A SolveOP call (Sec. IV-C) runs ~600 move evaluations of a few thousand matrix entries each, and
in numpy each evaluation is tens of array operations whose call overhead outweighs the
arithmetic (the solver's own work counter charges 20 000 entries of overhead per evaluation).
Here the greedy insertion, 2-opt, relocate and replace moves are one loop each.

**The same search.**  Every move evaluates the same cost entries with the same floating-point
operations in the same order as the numpy expressions ((a + b) - c, never fused: numba does not
contract without fastmath), picks the same move (argmin / argmax: the first extremum in row-major
order, as numpy's), changes the route the same way and adds the same count to the work counter,
so the ILS takes the same path and stops at the same point.  Route lengths and rewards summed
over the whole route use numpy's own pairwise summation order (:func:`pairwise_sum`; a plain
loop would differ in the last bits).  A whole descent (:func:`local_search`: insert, 2-opt,
relocate, insert, replace until nothing changes) is one call, so the ILS pays Python's call
overhead once per round rather than per move.  What stays in numpy: the random draws
(perturbation, the GRASP restricted candidate list, which :func:`fill_step` stops for).
"""
from __future__ import annotations

import numba as nb
import numpy as np

_JIT = dict(cache=True, error_model="numpy")


@nb.njit(**_JIT)
def cheapest_edges(E, seq, cand, best_c, best_e):
    """Per candidate c = cand[j], its cheapest insertion edge of ``seq``: over the (k + 1) x m
    insertion costs E[seq[e], c] + E[seq[e + 1], c] - E[seq[e], seq[e + 1]] (op_solver's
    _insertion_costs), best_e[j] = the argmin of column j (numpy's argmin: the first minimum) and
    best_c[j] its cost.  The same entries, row by row, without storing the matrix."""
    n_e, m = seq.size - 1, cand.size
    for e in range(n_e):
        a, b = seq[e], seq[e + 1]
        ab = E[a, b]
        for j in range(m):
            c = cand[j]
            v = E[a, c] + E[b, c] - ab
            if e == 0 or v < best_c[j]:
                best_c[j] = v
                best_e[j] = e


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
    none fits (:func:`fill_start`, then :func:`fill_step` without a draw).  Returns (route,
    length, inserted, work)."""
    best_c, best_pred, lb, alive, route, state = fill_start(E, seq, length, cand, overhead)
    idx = np.empty(cand.size, dtype=np.int64)
    ratio = np.empty(cand.size)
    _, length = fill_step(E, r, cand, best_c, best_pred, lb, alive, route, state, length, budget, eps, overhead,
                          -1, 1, idx, ratio)
    n = state[0]
    return route[:n].copy(), length, n > seq.size, state[2]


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
    """op_solver._Search.relocate: move single nodes to their best other edge while that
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
def _block_sum(a, lo, n):
    """numpy's pairwise_sum on a[lo:lo + n] for n <= 128: a plain loop from 0.0 below 8 elements,
    else eight interleaved partial sums, combined as a tree, then the rest in order."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    stop = n - n % 8
    while i < stop:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@nb.njit(**_JIT)
def pairwise_sum(a):
    """numpy's sum of a contiguous float64 vector, operation for operation: numpy's pairwise
    summation splits a vector longer than 128 into halves at a multiple of 8 and adds the two
    halves' sums; blocks of <= 128 are summed by :func:`_block_sum`.  The recursion runs on an
    explicit stack (numba's cache does not keep recursive functions safely), so a route length or
    reward summed here has the bits ``float(a.sum())`` has."""
    n = a.size
    if n <= 128:
        return _block_sum(a, 0, n)
    seg_lo = np.empty(64, dtype=np.int64)
    seg_n = np.empty(64, dtype=np.int64)
    stage = np.zeros(64, dtype=np.int64)
    vals = np.empty(64)
    top, nv = 0, 0
    seg_lo[0], seg_n[0], stage[0] = 0, n, 0
    while top >= 0:
        lo, m = seg_lo[top], seg_n[top]
        if m <= 128:
            vals[nv] = _block_sum(a, lo, m)
            nv += 1
            top -= 1
            continue
        half = m // 2
        half -= half % 8
        if stage[top] == 0:            # left half first
            stage[top] = 1
            top += 1
            seg_lo[top], seg_n[top], stage[top] = lo, half, 0
        elif stage[top] == 1:          # then the right half
            stage[top] = 2
            top += 1
            seg_lo[top], seg_n[top], stage[top] = lo + half, m - half, 0
        else:                          # left + right
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
            top -= 1
    return vals[0]


@nb.njit(**_JIT)
def route_length(E, seq):
    """op_solver._Search.length: float(E[seq[:-1], seq[1:]].sum()), numpy's summation order."""
    el = np.empty(seq.size - 1)
    for e in range(seq.size - 1):
        el[e] = E[seq[e], seq[e + 1]]
    return pairwise_sum(el)


@nb.njit(**_JIT)
def route_reward(r, seq):
    """op_solver._Search.reward: float(r[seq].sum()), numpy's summation order."""
    v = np.empty(seq.size)
    for e in range(seq.size):
        v[e] = r[seq[e]]
    return pairwise_sum(v)


@nb.njit(**_JIT)
def unrouted(n, seq, forbid):
    """op_solver._Search._unrouted: the nodes 0..n-1 not in seq[1:-1] nor in ``forbid``, ascending."""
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
    """op_solver._Search.local_search with the compiled moves, as one call: insert (without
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


@nb.njit(**_JIT)
def fill_start(E, seq, length, cand, overhead):
    """The start of op_solver._Search.fill (any rcl): each candidate's cheapest edge of ``seq``
    (its insertion-cost matrix, counted as evaluated) and the state :func:`fill_step` continues
    from.  Returns (best_c, best_pred, lb, alive, route, state = [route length n, alive count, work])."""
    m = cand.size
    best_c = np.empty(m)
    best_e = np.empty(m, dtype=np.int64)
    cheapest_edges(E, seq, cand, best_c, best_e)
    best_pred = np.empty(m, dtype=np.int64)
    for j in range(m):
        best_pred[j] = seq[best_e[j]]
    route = np.empty(seq.size + m, dtype=np.int64)
    route[:seq.size] = seq
    state = np.array([seq.size, m, (seq.size - 1) * m + overhead], dtype=np.int64)
    return best_c, best_pred, np.full(m, np.inf), np.ones(m, dtype=np.bool_), route, state


@nb.njit(**_JIT)
def fill_step(E, r, cand, best_c, best_pred, lb, alive, route, state, length, budget, eps, overhead,
              pick, rcl, idx, ratio):
    """op_solver._Search.fill's loop from :func:`fill_start`'s state: insert ``pick`` (a position
    in ``cand``, -1: none), then insert while the choice needs no random draw (rcl = 1 or a single
    feasible candidate: the best ratio).  Stops when no candidate fits (returns (0, length)) or
    when several do and rcl > 1: then ``idx[:count]``, ``ratio[:count]`` hold the feasible
    positions and their ratios, as the numpy expressions give them, for the caller's restricted
    candidate list and draw (returns (count, length)).  ``state`` and the arrays are updated in place."""
    m = cand.size
    j = pick
    while True:
        if j >= 0:
            n = state[0]
            x, a = cand[j], best_pred[j]
            n, b = _insert_after(route, n, a, x)
            state[0] = n
            length += best_c[j]
            alive[j] = False
            state[1] -= 1
            if state[1] == 0:
                return 0, length
            e_ax, e_xb = E[a, x], E[x, b]
            for q in range(m):
                c = cand[q]
                c1 = E[a, c] + E[x, c] - e_ax
                c2 = E[x, c] + E[b, c] - e_xb
                bc = best_c[q]
                if best_pred[q] == a:
                    lb[q] = min(lb[q], bc)
                    bc = np.inf
                if c1 < bc:
                    bc = c1
                    best_pred[q] = a
                if c2 < bc:
                    bc = c2
                    best_pred[q] = x
                best_c[q] = bc
        slack = budget - length + eps
        n = state[0]
        n_u = 0
        for q in range(m):
            if alive[q] and best_c[q] > lb[q] and lb[q] <= slack:
                idx[n_u] = q
                n_u += 1
        if n_u > 0:
            cur = route[:n]
            sub_c = np.empty(n_u)
            sub_e = np.empty(n_u, dtype=np.int64)
            cheapest_edges(E, cur, cand[idx[:n_u]], sub_c, sub_e)
            state[2] += (n - 1) * n_u + overhead
            for u in range(n_u):
                q = idx[u]
                best_c[q] = sub_c[u]
                best_pred[q] = cur[sub_e[u]]
                lb[q] = np.inf
        count = 0
        jbest = -1
        rbest = 0.0
        for q in range(m):
            if alive[q] and best_c[q] <= slack:
                rq = r[cand[q]] / (max(best_c[q], 0.0) + 1e-6)
                idx[count] = q
                ratio[count] = rq
                count += 1
                if jbest < 0 or rq > rbest:
                    jbest, rbest = q, rq
        if count == 0:
            return 0, length
        if rcl > 1 and count > 1:
            return count, length
        j = jbest



@nb.njit(**_JIT)
def gather(mat, rows, cols, symmetric):
    """mat[rows][:, cols] in one pass (the all-pairs caches of graph.py and planner.py), with the
    layout numpy gives that expression: Fortran order (the column index is advanced last).  The
    layout matters: LAPACK takes another path on a C-ordered Gram matrix, with other bits.
    ``symmetric``: mat equals its transpose bit for bit (the caller checked), so column j of the
    result is read along row cols[j] of mat, in memory order."""
    out = np.empty((cols.size, rows.size))
    if symmetric:
        for j in range(cols.size):
            src = mat[cols[j]]
            for i in range(rows.size):
                out[j, i] = src[rows[i]]
        return out.T
    for i in range(rows.size):
        src = mat[rows[i]]
        for j in range(cols.size):
            out[j, i] = src[cols[j]]
    return out.T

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
