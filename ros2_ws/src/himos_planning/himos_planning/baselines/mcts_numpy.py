"""The numpy reference of the MCTS search (baselines/mcts.py): the search as numpy arrays and
Python objects, which the compiled kernel (:mod:`.mcts_kernel`) must reproduce.

It is the search the project flew before the kernel (issue 23: the kernel is tested against
it, decision for decision, over whole missions), with one change: the reward sums are float64
(from the float32 window values), so that the kernel can equal them to 1e-12 relative - a
float32 sum's rounding depends on numpy's summation order, which a loop cannot reproduce.  The
sampled outcomes, and so the window updates, are float32 as before.

``MctsPlanner(kernel="numpy")`` flies it; it is ~15x slower than the kernel at batch 1.
"""
from __future__ import annotations

import math

import numpy as np

from himos_planning.baselines.mcts_tables import _F, _SUB, _SUB_DLC, _binary_entropy, _tables_index

_V, _W = 0.5, 1.0
_VD = _V / math.sqrt(2.0)
#: Tab. I action space, body frame [v_x, v_y, omega].
ACTIONS = np.array([
    [_V, 0.0, 0.0],
    [0.0, _V, 0.0],
    [0.0, -_V, 0.0],
    [_VD, _VD, 0.0],
    [_VD, -_VD, 0.0],
    [_V, 0.0, _W / 2],
    [_V, 0.0, -_W / 2],
    [_V, 0.0, _W],
    [_V, 0.0, -_W],
])
N_ACTIONS = len(ACTIONS)
_ACTIONS_T = [tuple(float(v) for v in a) for a in ACTIONS]
_TWO_PI = 2.0 * math.pi
FORWARD = 0


class _Node:
    """A tree node: one pose, the admissible actions, per-action visits ``n`` and return sums
    ``w``, and its sensing geometry (FLS/FLC table row, window base cell, exact DLC cells)."""

    __slots__ = ("pose", "valid", "n", "w", "children", "visits", "tab", "base", "dlc")

    def __init__(self, pose, valid: list[int], geom):
        self.pose = pose
        self.valid = valid                  # admissible action indices, ascending
        # plain lists: a node has 9 entries, where numpy's per-call overhead would dominate
        self.n = [0.0] * N_ACTIONS
        self.w = [0.0] * N_ACTIONS
        self.children: list = [None] * N_ACTIONS
        self.visits = 0
        self.tab, self.base, self.dlc = geom


class NumpyUct:
    """The numpy search, a mixin of :class:`MctsPlanner` (which sets up the window and tables)."""

    # -- geometry -----------------------------------------------------------------------------
    def _next_poses(self, x, y, th):
        """x_{t+1} = f(x_t, u) (himos_core.vehicle.step) for every action: arrays (..., 9)."""
        x, y, th = (np.asarray(v, dtype=float)[..., None] for v in (x, y, th))
        c, s = np.cos(th), np.sin(th)
        dt = self.dt
        return (x + dt * (c * ACTIONS[:, 0] - s * ACTIONS[:, 1]), y + dt * (s * ACTIONS[:, 0] + c * ACTIONS[:, 1]),
                th + dt * ACTIONS[:, 2])

    def _inside(self, x, y):
        x0, x1, y0, y1 = self.extent
        return (x > x0) & (x < x1) & (y > y0) & (y < y1)

    def _valid(self, pose) -> list[int]:
        """Indices of the actions whose next position stays inside the map (all if none does)."""
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        dt = self.dt
        x0, x1, y0, y1 = self.extent
        ok = [a for a, (u0, u1, _) in enumerate(_ACTIONS_T)
              if x0 < x + dt * (c * u0 - s * u1) < x1 and y0 < y + dt * (s * u0 + c * u1) < y1]
        return ok or list(range(N_ACTIONS))

    def _next_pose(self, pose, a: int):
        u0, u1, u2 = _ACTIONS_T[a]
        c, s = math.cos(pose[2]), math.sin(pose[2])
        dt = self.dt
        return (pose[0] + dt * (c * u0 - s * u1), pose[1] + dt * (s * u0 + c * u1), pose[2] + dt * u2)

    def _geom(self, x, y, th):
        """(FLS/FLC table row, window base cell, DLC table row) of poses (arrays)."""
        fx = (x - self._wx0) / self.res
        fy = (y - self._wy0) / self.res
        col, row = fx.astype(np.intp), fy.astype(np.intp)   # fx, fy > 0: inside the window
        hb = np.rint((th % _TWO_PI) / _TWO_PI * self.hbins).astype(np.intp) % self.hbins
        ax, ay = fx - col, fy - row
        tab = _tables_index(np.minimum((ay * _SUB).astype(np.intp), _SUB - 1),
                            np.minimum((ax * _SUB).astype(np.intp), _SUB - 1), hb, self.hbins)
        dtab = _tables_index(np.minimum((ay * _SUB_DLC).astype(np.intp), _SUB_DLC - 1),
                             np.minimum((ax * _SUB_DLC).astype(np.intp), _SUB_DLC - 1), hb, self.hbins, _SUB_DLC)
        return tab, row * self.wsize + col, dtab

    def _geom_exact(self, pose):
        """A tree node's geometry: as :meth:`_geom`, with the DLC footprint computed exactly
        (SquareFootprint's test) as absolute window cells, padded with the sink."""
        fx = (pose[0] - self._wx0) / self.res
        fy = (pose[1] - self._wy0) / self.res
        col, row = int(fx), int(fy)
        hb = int(round((pose[2] % _TWO_PI) / _TWO_PI * self.hbins)) % self.hbins
        ax, ay = fx - col, fy - row
        tab = _tables_index(min(int(ay * _SUB), _SUB - 1), min(int(ax * _SUB), _SUB - 1), hb, self.hbins)
        base = row * self.wsize + col
        res = self.res
        dx = self._wx0 + (col + self._dlc_dc + 0.5) * res - pose[0]
        dy = self._wy0 + (row + self._dlc_dr + 0.5) * res - pose[1]
        c, s = math.cos(pose[2]), math.sin(pose[2])
        lon, lat = c * dx + s * dy, -s * dx + c * dy
        h, eps = self._dlc_half, 1e-9
        inside = (lon >= -h - eps) & (lon < h - eps) & (lat >= -h - eps) & (lat < h - eps)
        dlc = np.where(inside, base + self._dlc_off, self.sink)
        return tab, base, dlc

    # -- one simulated sensor update of a batch of simulations -----------------------------------
    def _sense(self, tab, base, dlc, es, ec, cov, rng) -> np.ndarray:
        """FLS, FLC, DLC at one simulated pose of each of B simulations: rewards (B,), and the
        sampled outcomes fused in place into the B window copies ``es``, ``ec``, ``cov``
        (arrays (B, cells + 1)).  ``tab``, ``base`` (B,): table rows and window base cells;
        ``dlc`` (B, k): absolute DLC cells (sink-padded).  A padded table entry points at or past
        the sink; clipping it to the sink makes it a dead, covered cell that is left unchanged.
        """
        n_b = base.size
        sink = self.sink
        stride = (np.arange(n_b, dtype=np.intp) * (sink + 1))[:, None]
        esf, ecf, covf = es.reshape(-1), ec.reshape(-1), cov.reshape(-1)
        alive = self._w_alive
        kinv = _F(self._kinv)
        reward = np.zeros(n_b)
        # FLS on s
        T = self.fls_tab
        cells = np.minimum(base[:, None] + T["off"][tab], sink)
        idx = cells + stride
        e_s, e_c = esf[idx], ecf[idx]
        ps = 1.0 / (1.0 + kinv * e_s / (1.0 + e_c))
        q = T["fp"][tab] + ps * T["dq"][tab]
        if self.w_fls:
            mi = _binary_entropy(q.astype(np.float64)) - T["h_fp"][tab] - ps.astype(np.float64) * T["dh"][tab]
            reward += self.w_fls * (mi * alive[cells]).sum(axis=1)
        z = rng.random(q.shape, dtype=_F) < q
        esf[idx] = np.clip(e_s * np.where(z, T["f1"][tab], T["f0"][tab]), self._es_lo, self._es_hi)
        # FLC on c (after the FLS update, as Belief.update does)
        F = self.flc_tab
        cells = np.minimum(base[:, None] + F["off"][tab], sink)
        idx = cells + stride
        e_s, e_c = esf[idx], ecf[idx]
        pc = e_c / (1.0 + e_c) / (1.0 + kinv * e_s / (1.0 + e_c))
        q = F["fp"][tab] + pc * F["dq"][tab]
        if self.w_flc:
            mi = _binary_entropy(q.astype(np.float64)) - F["h_fp"][tab] - pc.astype(np.float64) * F["dh"][tab]
            reward += self.w_flc * (mi * alive[cells]).sum(axis=1)
        z = rng.random(q.shape, dtype=_F) < q
        ecf[idx] = np.clip(e_c * np.where(z, F["f1"][tab], F["f0"][tab]), self._ec_lo, self._ec_hi)
        # DLC: expected newly sampled targets (history mask), then the noise-free outcome
        idx = dlc + stride
        e_s, e_c = esf[idx], ecf[idx]
        pc = e_c / (1.0 + e_c) / (1.0 + kinv * e_s / (1.0 + e_c))
        reward += (pc.astype(np.float64) * ~covf[idx]).sum(axis=1)
        hit = rng.random(pc.shape, dtype=_F) < pc
        ecf[idx] = np.where(hit, self._ec_hi, self._ec_lo)
        esf[idx[hit]] = self._es_lo
        covf[idx] = True
        return reward

    # -- search ----------------------------------------------------------------------------------
    def _new_node(self, pose) -> _Node:
        return _Node(pose, self._valid(pose), self._geom_exact(pose))

    def _select(self, node: _Node, rng) -> int:
        """UCB1 on min-max normalised means; untried actions first, in a seeded random order."""
        n, w = node.n, node.w
        untried = [a for a in node.valid if n[a] == 0.0]
        if untried:
            return untried[int(rng.integers(len(untried)))]
        q = {a: w[a] / max(n[a], 1.0) for a in node.valid}
        lo, hi = min(q.values()), max(q.values())
        span = hi - lo
        log_n = math.log(node.visits)
        best, best_score = -1, -math.inf
        for a in node.valid:                                  # the first maximum, as argmax
            score = ((q[a] - lo) / span if span > 0 else 0.0) + self.c_uct * math.sqrt(log_n / max(n[a], 1.0))
            if score > best_score:
                best, best_score = a, score
        return best

    def _descend(self, root: _Node, rng) -> list[tuple[_Node, int]]:
        """One simulation's tree policy: UCB1 down to a new leaf (or ``depth`` steps).

        The visit is counted on the way down (a virtual loss: the return is added at the
        backup), so that the other simulations of the same batch spread over the tree.
        """
        path: list[tuple[_Node, int]] = []
        node = root
        for _ in range(self.depth):
            a = self._select(node, rng)
            node.n[a] += 1.0
            node.visits += 1
            path.append((node, a))
            child = node.children[a]
            if child is None:
                node.children[a] = self._new_node(self._next_pose(node.pose, a))
                break
            node = child
        return path

    def _rollout(self, x, y, th, rng):
        """Rollout policy on B poses (module docstring): surge on with probability
        ``rollout_forward``, else a uniform random action; one that leaves the map is replaced by
        a uniform random admissible one (any action if none is)."""
        nx, ny, nth = self._next_poses(x, y, th)
        ok = self._inside(nx, ny)
        n_b = x.size
        a = rng.integers(N_ACTIONS, size=n_b)
        a = np.where((rng.random(n_b) < self.p_forward) & ok[:, FORWARD], FORWARD, a)
        bad = ~ok[np.arange(n_b), a]
        if bad.any():
            keys = rng.random((n_b, N_ACTIONS)) + np.where(ok.any(axis=1, keepdims=True), ok, True)
            a = np.where(bad, np.argmax(keys, axis=1), a)
        i = np.arange(n_b)
        return nx[i, a], ny[i, a], nth[i, a]

    def _simulate(self, root: _Node, n_b: int, rng) -> None:
        """``n_b`` simulations at once: descend, then sense the ``depth`` steps of all of them in
        vectorised form (tree steps at their nodes' exact geometry, rollout steps from the
        tables), and back up the discounted return of every suffix."""
        paths = [self._descend(root, rng) for _ in range(n_b)]
        lens = np.array([len(pth) for pth in paths])
        nodes = [[nd.children[a] for nd, a in pth] for pth in paths]       # the pose after each action
        es = np.tile(self._w_es, (n_b, 1))
        ec = np.tile(self._w_ec, (n_b, 1))
        cov = np.tile(self._w_cov, (n_b, 1))
        rewards = np.zeros((n_b, self.depth))
        last = [nds[-1].pose for nds in nodes]
        x = np.array([p[0] for p in last])
        y = np.array([p[1] for p in last])
        th = np.array([p[2] for p in last])
        kd = self.dlc_tab.shape[1]
        for k in range(self.depth):
            in_tree = lens > k
            tab = np.empty(n_b, dtype=np.intp)
            base = np.empty(n_b, dtype=np.intp)
            dlc = np.full((n_b, kd), self.sink, dtype=np.intp)
            for b in np.flatnonzero(in_tree):
                nd = nodes[b][k]
                tab[b], base[b] = nd.tab, nd.base
                dlc[b, :nd.dlc.size] = nd.dlc
            roll = ~in_tree
            if roll.any():
                x[roll], y[roll], th[roll] = self._rollout(x[roll], y[roll], th[roll], rng)
                t_r, b_r, d_r = self._geom(x[roll], y[roll], th[roll])
                tab[roll], base[roll] = t_r, b_r
                dlc[roll] = np.minimum(b_r[:, None] + self.dlc_tab[d_r], self.sink)
            rewards[:, k] = self._sense(tab, base, dlc, es, ec, cov, rng)
        returns = np.zeros_like(rewards)
        g = np.zeros(n_b)
        for k in range(self.depth - 1, -1, -1):
            g = rewards[:, k] + self.gamma * g
            returns[:, k] = g
        for b, pth in enumerate(paths):
            ret = returns[b].tolist()
            for k, (nd, a) in enumerate(pth):
                nd.w[a] += ret[k]

    def decide_numpy(self, pose, rng) -> tuple[int, _Node, int]:
        """The search from ``pose`` (window already cut): (action, root, simulations done)."""
        import time
        t0 = time.perf_counter()
        root = self._new_node(pose)
        done = 0
        if self.sims > 0:
            while done < self.sims:
                n_b = min(self.batch, self.sims - done)
                self._simulate(root, n_b, rng)
                done += n_b
        else:
            deadline = t0 + self.time_budget
            while True:
                self._simulate(root, self.batch, rng)
                done += self.batch
                if time.perf_counter() >= deadline:
                    break
        best = max(root.valid, key=lambda a: (root.n[a], root.w[a] / max(root.n[a], 1.0)))
        return int(best), root, done
