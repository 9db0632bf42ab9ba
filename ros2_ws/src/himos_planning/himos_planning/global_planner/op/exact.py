"""Exact orienteering solvers, the references :func:`~.ils.solve_op` is tested against.

:func:`solve_op_brute_force` enumerates every feasible open path (depth-first, pruned by the
budget and by an optimistic reward bound); :func:`solve_op_exact` is a subset dynamic programme
(Held-Karp for open paths).  Same problem and result type as :func:`~.ils.solve_op`.
"""
from __future__ import annotations

import numpy as np

from himos_planning.global_planner.op.problem import EPS, GAIN, OPResult, candidates, distances, path_length

__all__ = ["solve_op_brute_force", "solve_op_exact"]


def solve_op_brute_force(start: np.ndarray, points: np.ndarray, rewards: np.ndarray, budget: float,
                         *, dist: np.ndarray | None = None, start_dist: np.ndarray | None = None) -> OPResult:
    """Exact OP by depth-first enumeration of every feasible open path (small instances).

    Pruned by the budget and by an optimistic bound (current reward + every remaining node that
    is still within the remaining budget of the current node); ties in reward go to the
    shorter path.
    """
    rewards = np.asarray(rewards, dtype=np.float64).ravel()
    points, dist, start_dist = distances(start, points, dist, start_dist)
    cand = candidates(rewards, start_dist, budget)
    if cand.size > 12:
        raise ValueError(f"brute force is for at most 12 rewarding nodes, got {cand.size}")
    d = dist[np.ix_(cand, cand)].tolist()
    ds = start_dist[cand].tolist()
    r = rewards[cand].tolist()
    n = len(r)
    best = [0.0, 0.0, ()]

    def visit(last: int, used: int, length: float, reward: float, path: tuple) -> None:
        if reward > best[0] + GAIN or (abs(reward - best[0]) <= GAIN and length < best[1] - 1e-10):
            best[0], best[1], best[2] = reward, length, path
        row = ds if last < 0 else d[last]
        left = budget - length + EPS
        nxt = [j for j in range(n) if not used >> j & 1 and row[j] <= left]
        if not nxt or reward + sum(r[j] for j in nxt) < best[0] - GAIN:
            return
        for j in nxt:
            visit(j, used | 1 << j, length + row[j], reward + r[j], path + (j,))

    visit(-1, 0, 0.0, 0.0, ())
    route = cand[list(best[2])] if best[2] else np.zeros(0, dtype=np.int64)
    return OPResult(np.asarray(route, dtype=np.int64), float(rewards[route].sum()),
                    path_length(start, points, route), 0, int(cand.size))


def solve_op_exact(start: np.ndarray, points: np.ndarray, rewards: np.ndarray, budget: float,
                   *, dist: np.ndarray | None = None, start_dist: np.ndarray | None = None) -> OPResult:
    """Exact OP by dynamic programming over node subsets (Held-Karp for open paths).

    L[S, j] = shortest path from the start visiting exactly the set S and ending at j; the answer
    is the most rewarding S with min_j L[S, j] <= budget.  O(2^n n^2), for n <= 16.
    """
    rewards = np.asarray(rewards, dtype=np.float64).ravel()
    points, dist, start_dist = distances(start, points, dist, start_dist)
    cand = candidates(rewards, start_dist, budget)
    n = cand.size
    if n > 16:
        raise ValueError(f"the subset DP is for at most 16 rewarding nodes, got {n}")
    if n == 0:
        return OPResult(np.zeros(0, dtype=np.int64), 0.0, 0.0, 0, 0)
    d = dist[np.ix_(cand, cand)]
    r = rewards[cand]
    full = 1 << n
    L = np.full((full, n), np.inf)
    back = np.full((full, n), -1, dtype=np.int64)
    for j in range(n):
        L[1 << j, j] = start_dist[cand[j]]
    bits = np.array([[m >> j & 1 for j in range(n)] for m in range(full)], dtype=bool)
    for m in range(1, full):
        row = L[m]
        if not np.isfinite(row).any():
            continue
        # extend by every k not in m
        tot = row[:, None] + d                          # from j to k
        k_best = np.argmin(tot, axis=0)
        val = tot[k_best, np.arange(n)]
        for k in np.flatnonzero(~bits[m] & (val <= budget + EPS)):
            nm = m | 1 << k
            if val[k] < L[nm, k]:
                L[nm, k] = val[k]
                back[nm, k] = k_best[k]
    shortest = L.min(axis=1)
    feasible = shortest <= budget + EPS
    feasible[0] = True
    reward_of = bits.astype(np.float64) @ r
    score = np.where(feasible, reward_of, -np.inf)
    top = score.max()
    ties = np.flatnonzero(score >= top - GAIN)
    m = int(ties[np.argmin(np.where(ties == 0, 0.0, shortest[ties]))])
    path = []
    if m:
        j = int(np.argmin(L[m]))
        while m:
            path.append(j)
            pj = int(back[m, j])
            m ^= 1 << j
            j = pj
    route = cand[path[::-1]]
    return OPResult(np.asarray(route, dtype=np.int64), float(rewards[route].sum()),
                    path_length(start, points, route), 0, int(n))
