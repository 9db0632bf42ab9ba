"""The orienteering problem of SolveOP (HIMoS Sec. IV-C) and the state one ILS run keeps of it.

Problem: an **open path** from the vehicle position s (not a node) through distinct nodes,
maximising the sum of node rewards, with Euclidean length <= D_rem.  Nodes with reward <= 0
(visited ones, Eq. 5) can only lengthen a path and are never routed; nodes farther than D_rem
from s cannot be reached and are dropped before the search.

The route end is handled with a virtual terminal T whose distance to every node is 0, so the
open path is a path s -> ... -> T and every move is written once for the interior and the end
(:class:`SearchState`).  (``end_cost`` may give T's edges a cost instead: the last half of a node
cost split evenly over a node's two edges, so that the matrix stays symmetric; ``t_local_mode:
dynamics``, time_budget.py.)  :data:`OVERHEAD` and the state's ``work`` counter measure the
search's effort in matrix entries, a deterministic proxy of CPU time that ends the search.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from himos_planning.global_planner.op.compiled.sums import route_length, route_reward

EPS = 1e-9          # length tolerance [m]: a route may exceed the budget by rounding only
GAIN = 1e-12        # minimum reward / length improvement that counts
#: effort charged per move evaluation on top of its matrix entries: the numpy call overhead of
#: one evaluation (~0.1 ms) at the ~200 M entries/s this code reaches on large matrices
OVERHEAD = 20_000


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


def distances(start, points, dist, start_dist):
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    start = np.asarray(start, dtype=np.float64).reshape(2)
    if start_dist is None:
        start_dist = np.hypot(points[:, 0] - start[0], points[:, 1] - start[1])
    if dist is None:
        dist = cdist(points, points)
    return points, np.asarray(dist, dtype=np.float64), np.asarray(start_dist, dtype=np.float64)


def candidates(rewards: np.ndarray, start_dist: np.ndarray, budget: float) -> np.ndarray:
    return np.flatnonzero((rewards > 0.0) & (start_dist <= budget + EPS))


class SearchState:
    """State of one ILS run over n candidate nodes (local indices 0..n-1, S = n, T = n + 1): the
    matrix E of the nodes, S and T, the rewards, the budget, the random generator and the work
    counter.  The stages' methods are :class:`~.construction.Construction`'s and
    :class:`~.moves.Moves`'; :class:`~.ils._Search` is all of them."""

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
        # the moves compiled (op/compiled: the same moves, bit for bit) or in numpy (the reference)
        self.compiled = compiled

    def length(self, seq: np.ndarray) -> float:
        if self.compiled:          # the same sum, numpy's pairwise order (compiled.sums.pairwise_sum)
            return route_length(self.E, seq)
        return float(self.E[seq[:-1], seq[1:]].sum())

    def reward(self, seq: np.ndarray) -> float:
        if self.compiled:
            return route_reward(self.r, seq)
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
