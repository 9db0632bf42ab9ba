"""MCTS baseline (HIMoS Sec. VI): the non-myopic core of SASS, at fixed altitude with FLS/FLC/DLC.

**Against SASS (issue 14).**  The paper ports "the core non-myopic planning framework used in
SASS" (``sass_paper``).  Neither the SASS paper nor its code could be read here (the shipped
LaTeX has no bibliography; no public copy was found in the documentation, code and issue
corpora), so the port follows what HIMoS says of it, and every choice beyond that is ours:

* *as the paper says*: the nine Tab. I actions, one decision per 0.5 s step (Sec. VI); the DLC
  reward is Eq. (4)'s expected newly sampled targets with the history mask; the budget is "a
  strict 0.5 s rollout limit" per decision (Sec. VI-C), here ``sims`` = what 0.5 s bought;
* *our choices*: open-loop UCT with sampled observations fused by Eq. (3); an FLC/FLS
  information-gain term (without it the search has no pull towards unseen habitat), weighted
  w_search : w_sub; a discount; a fixed depth (habitat farther than depth x 0.25 m + the FLS
  range earns nothing: the paper's "struggles to identify distant unvisited habitats"); a
  forward-biased random rollout; no tree reuse between decisions (reuse would strengthen the
  baseline; not done).  None weakens the baseline against the paper's description; the values
  and the measurements behind them are the ``mcts:`` block of the parameter file, tuned like
  every planner's (``himos tune``, ``tuning.yaml``).

**Actions.**  Exactly Tab. I (body frame [v_x, v_y, omega]): surge, sway left/right, the two
diagonals, surge with a half or full yaw rate either way; v = 0.5 m/s, omega = 1.0 rad/s,
v_d = v / sqrt(2).  Actions whose next position leaves the map are excluded (in the tree and
the rollout); if none is left, all nine are allowed and the simulator stops the vehicle.

**Search.**  UCT (UCB1 on an open-loop tree of action sequences, Kocsis & Szepesvari 2006); the
kinematics are deterministic, so a tree node is one pose and only observations are random.  A
simulation descends by UCB1 (untried actions first, in a seeded random order), adds one node,
continues with the rollout policy to ``depth`` steps, and backs up the discounted return of
every suffix; the decision is the most visited root action (ties: the higher mean).
Simulations run in batches of ``batch``: each descends counting a virtual loss, then the batch
is simulated at once as numpy arrays, then backed up (``batch = 1`` is sequential UCT).

**Sampled observations.**  Each simulation draws FLS, FLC and DLC outcomes from the *current
belief*, z ~ Bernoulli(P_FP + p (P_TP - P_FP)) with the Tab. I profiles, and fuses them with
Eq. (3) (saturation and s/c coupling as in :class:`himos_planning.belief.Belief`): a particle
estimate of E_B in Eq. (4).  Fusing the mean outcome instead would bias repeated looks towards
the currently more probable state, so information gain and the DLC credit would be wrong.
With a fixed seed and simulation count the decisions repeat exactly (one generator per
decision, seeded with (mission seed, decision index)).

**Reward of a simulated step** (FLS, FLC, DLC at the new pose, in the belief's update order)::

    r = sum_{j in DLC footprint, not yet covered} P(c_j = 1)                       (Eq. 4)
        + info_weight * ( sum_{i in FLC sector} I(c_i; z_i)
                          + fls_weight * sum_{i in FLS sector} I(s_i; z_i) )

I(x; z) = H(x) - E_z H(x | z), the expected entropy reduction of one binary observation
[nats], from the branch belief (Rao-Blackwellised).  The history mask xi holds, including cells
covered earlier in the same branch.

**Rollout.**  With probability ``rollout_forward`` surge straight on, otherwise a uniform random
admissible action: it carries the FOVs over new seabed instead of jittering in place.

**Cheap simulations.**  No Python loop over cells.  Per decision the belief is cut to a window
around the vehicle (h = depth + R_FLS / res + 4 cells each way, cells outside the map dead),
held as exp(-l_s) and exp(l_c) so that an update is one product; each simulation of a batch
works on its own copy.  FLS and FLC sectors come from tables per sub-cell position and heading
bin (:mod:`.mcts_tables`), padded to one length with a dead *sink* cell; the DLC footprint of a
tree node is exact and cached with the node.

**Budget.**  ``sims`` simulations per decision (deterministic), ``sims_cheap`` for the
``mcts_cheap`` planner, or with ``sims = 0`` batches until ``time_budget_s`` of wall clock (the
paper's literal rule; machine-dependent).  Each decision's wall time goes to
``timings.local_solve_s``; ``benchmarks/bench_mcts.py`` measures the cost per decision.
"""
from __future__ import annotations

import math
import time

import numpy as np

from himos_core.planner_api import MissionContext, PlannerTimings
from himos_core.sensors import flc_model, fls_model
from himos_planning.baselines.mcts_tables import (_F, _SUB, _SUB_DLC, _binary_entropy, _footprint_tables,
                                                  _sector_tables, _tables_index)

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


class MctsPlanner:
    """UCT over simulated sensing futures (module docstring); ``setting`` = 'default' | 'cheap'."""

    needs_ground_truth = False
    uses_budget = False     # its controls never read the mission budget (see Planner.uses_budget)

    def __init__(self, setting: str = "default", sims: int | None = None, name: str | None = None,
                 batch: int | None = None):
        if setting not in ("default", "cheap"):
            raise ValueError(f"MCTS setting must be 'default' or 'cheap', got {setting!r}")
        self.setting = setting
        self._sims_override = sims
        self._batch_override = batch
        self.name = name or ("mcts" if setting == "default" else "mcts_cheap")
        self.timings = PlannerTimings()
        self.sims_done: list[int] = []

    # -- set-up -----------------------------------------------------------------------------
    def reset(self, ctx: MissionContext) -> None:
        p = ctx.params
        m = p.mcts
        self.ctx = ctx
        self.mp = m
        self.grid = g = ctx.grid
        self.dt = p.vehicle.dt
        self.extent = g.extent
        if self._sims_override is not None:
            self.sims = int(self._sims_override)
        else:
            self.sims = m.sims if self.setting == "default" else m.sims_cheap
        self.batch = int(self._batch_override if self._batch_override is not None else m.batch)
        if self.batch < 1:
            raise ValueError(f"MCTS batch must be >= 1, got {self.batch}")
        self.time_budget = m.time_budget_s
        self.depth = m.depth
        self.gamma = m.discount
        self.c_uct = m.c_uct
        self.w_flc = m.info_weight
        self.w_fls = m.info_weight * m.fls_weight
        self.p_forward = m.rollout_forward
        self.hbins = m.heading_bins
        self.l_min, self.l_max = p.belief.l_min, p.belief.l_max
        self._kinv = 1.0 / (1.0 - p.belief.prior)
        fls, flc = fls_model(p), flc_model(p)
        self.res = res = g.resolution
        self.half = int(self.depth + math.ceil(max(fls.range, flc.range) / res) + 4)
        self.wsize = 2 * self.half + 1
        self.sink = self.wsize * self.wsize          # one extra cell after the window (see _sense)
        key = (res, self.hbins, self.wsize, fls, flc, p.sensors.dlc.side)
        if getattr(self, "_tables_key", None) != key:
            # FLS updates es = exp(-l_s), FLC updates ec = exp(+l_c) (see _window)
            self.fls_tab = _sector_tables(fls, res, self.hbins, self.wsize, -1.0)
            self.flc_tab = _sector_tables(flc, res, self.hbins, self.wsize, +1.0)
            self.dlc_tab = _footprint_tables(p.sensors.dlc.side, res, self.hbins, self.wsize)
            self._tables_key = key
        k = int(math.ceil(p.sensors.dlc.side / math.sqrt(2.0) / res)) + 1
        dr, dc = np.mgrid[-k:k + 1, -k:k + 1]
        self._dlc_dr, self._dlc_dc = dr.ravel(), dc.ravel()
        self._dlc_off = (self._dlc_dr * self.wsize + self._dlc_dc).astype(np.intp)
        self._dlc_half = p.sensors.dlc.side / 2.0
        self.timings = PlannerTimings()
        self.sims_done = []
        self.decisions = 0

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

    # -- window ---------------------------------------------------------------------------------
    def _window(self, pose, belief) -> None:
        """Cut the belief to the (2h+1)^2 window around the vehicle cell (outside the map: dead).

        The window holds es = exp(-l_s) and ec = exp(l_c), so that one Eq. (3) update is a
        product with a tabulated factor and P(s=1) = 1 / (1 + es / ((1 - pi)(1 + ec))),
        P(c=1) = ec / (1 + ec) P(s=1) (Belief's s/c coupling) need no exp or log.  One more
        cell, the *sink*, follows the window: dead and covered, it absorbs the tables' padding.
        """
        g = self.grid
        r0, c0 = g.cell_of(pose[0], pose[1])
        r0 = int(min(max(r0, 0), g.height - 1))
        c0 = int(min(max(c0, 0), g.width - 1))
        h, n = self.half, self.wsize
        self._wx0 = g.origin_x + (c0 - h) * g.resolution
        self._wy0 = g.origin_y + (r0 - h) * g.resolution
        ls = np.full((n, n), self.l_max)
        lc = np.full((n, n), self.l_min)
        cov = np.ones((n, n), dtype=bool)
        alive = np.zeros((n, n))
        ra, rb = max(0, r0 - h), min(g.height, r0 + h + 1)
        ca, cb = max(0, c0 - h), min(g.width, c0 + h + 1)
        sl = (slice(ra - (r0 - h), rb - (r0 - h)), slice(ca - (c0 - h), cb - (c0 - h)))
        shape = g.shape
        ls[sl] = belief.l_s.reshape(shape)[ra:rb, ca:cb]
        lc[sl] = belief.l_c.reshape(shape)[ra:rb, ca:cb]
        cov[sl] = belief.dlc_covered.reshape(shape)[ra:rb, ca:cb]
        alive[sl] = 1.0
        self._w_es = np.append(np.exp(-ls).ravel(), 1.0).astype(_F)
        self._w_ec = np.append(np.exp(lc).ravel(), 1.0).astype(_F)
        self._w_cov = np.append(cov.ravel(), True)
        self._w_alive = np.append(alive.ravel(), 0.0).astype(_F)
        self._es_lo, self._es_hi = _F(math.exp(-self.l_max)), _F(math.exp(-self.l_min))
        self._ec_lo, self._ec_hi = _F(math.exp(self.l_min)), _F(math.exp(self.l_max))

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
            mi = _binary_entropy(q) - T["h_fp"][tab] - ps * T["dh"][tab]
            reward += self.w_fls * np.einsum("ij,ij->i", mi, alive[cells])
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
            mi = _binary_entropy(q) - F["h_fp"][tab] - pc * F["dh"][tab]
            reward += self.w_flc * np.einsum("ij,ij->i", mi, alive[cells])
        z = rng.random(q.shape, dtype=_F) < q
        ecf[idx] = np.clip(e_c * np.where(z, F["f1"][tab], F["f0"][tab]), self._ec_lo, self._ec_hi)
        # DLC: expected newly sampled targets (history mask), then the noise-free outcome
        idx = dlc + stride
        e_s, e_c = esf[idx], ecf[idx]
        pc = e_c / (1.0 + e_c) / (1.0 + kinv * e_s / (1.0 + e_c))
        reward += np.einsum("ij,ij->i", pc, ~covf[idx])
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

    def decide(self, pose, belief, seed: int) -> tuple[int, _Node]:
        """Run the search from ``pose``; return (action index, root).  Deterministic in sims mode."""
        t0 = time.perf_counter()
        rng = np.random.default_rng([int(seed), self.decisions])
        pose = tuple(float(v) for v in np.asarray(pose, dtype=float)[:3])
        self._window(pose, belief)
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
        self.sims_done.append(done)
        return int(best), root

    def control(self, t: float, pose: np.ndarray, belief) -> np.ndarray:
        t0 = time.perf_counter()
        a, _ = self.decide(pose, belief, self.ctx.seed)
        self.decisions += 1
        self.timings.local_solve_s.append(time.perf_counter() - t0)
        return ACTIONS[a].copy()
