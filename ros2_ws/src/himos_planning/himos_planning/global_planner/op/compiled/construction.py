"""The GRASP construction of SolveOP's ILS compiled (numba): greedy insertion by reward / insertion cost.

Move for move ``Construction.fill`` of op/construction.py (:mod:`himos_planning.global_planner.op.compiled`
says how "the same" is kept): :func:`fill_greedy` inserts while a node fits (rcl = 1),
:func:`fill_start` and :func:`fill_step` run the same loop between the random draws of a restricted
candidate list (rcl > 1), which stay in numpy.
"""
from __future__ import annotations

import numba as nb
import numpy as np

#: The production compile: cached, numpy's error model, no fastmath (test_kernel_numerics.py).
_JIT = dict(cache=True, error_model="numpy")


@nb.njit(**_JIT)
def cheapest_edges(E, seq, cand, best_c, best_e):
    """Per candidate c = cand[j], its cheapest insertion edge of ``seq``: over the (k + 1) x m
    insertion costs E[seq[e], c] + E[seq[e + 1], c] - E[seq[e], seq[e + 1]] (``SearchState._insertion_costs``), best_e[j] = the argmin of column j (numpy's argmin: the first minimum) and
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
    """``Construction.fill`` (op/construction.py) with rcl = 1: insert the best reward / insertion-cost ratio until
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
def fill_start(E, seq, length, cand, overhead):
    """The start of ``Construction.fill`` (op/construction.py; any rcl): each candidate's cheapest edge of ``seq``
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
    """``Construction.fill``'s loop from :func:`fill_start`'s state: insert ``pick`` (a position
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
