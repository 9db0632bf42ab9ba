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
``batch = 1`` (the faithful setting, issue 23) is sequential UCT; with ``batch > 1`` that many
simulations descend together counting a virtual loss, are simulated, then backed up.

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

**Compiled search.**  A decision runs in :mod:`.mcts_kernel` (numba): the tree, the rollouts
and the sampled sensing in machine code, on the same random stream and float32 belief
arithmetic as the numpy reference :mod:`.mcts_numpy` (``kernel="numpy"``), so that both take the
same decisions (tests: the kernel's steps against the reference on random inputs, and whole
missions action for action).

**Cheap simulations.**  Per decision the belief is cut to a window
around the vehicle (h = depth + R_FLS / res + 4 cells each way, cells outside the map dead),
held as exp(-l_s) and exp(l_c) so that an update is one product; each simulation of a batch
works on its own copy.  FLS and FLC sectors come from tables per sub-cell position and heading
bin (:mod:`.mcts_tables`), padded to one length with a dead *sink* cell; the DLC footprint of a
tree node is exact and cached with the node.  The kernel skips the padding (it neither rewards
nor updates) but consumes its random draws.

**Budget.**  ``sims`` simulations per decision (deterministic), ``sims_cheap`` for the
``mcts_cheap`` planner, ``sims_deep`` for ``mcts_deep`` (the check whether more search removes the
plateau), or with ``sims = 0`` batches until ``time_budget_s`` of wall clock (the
paper's literal rule; machine-dependent).  Each decision's wall time goes to
``timings.local_solve_s``; ``benchmarks/bench_mcts.py`` measures the cost per decision.
"""
from __future__ import annotations

import math
import time

import numpy as np

from himos_core.params.baselines import MCTS_SIMS_FIELD
from himos_core.planner_api import MissionContext, PlannerTimings
from himos_core.sensors import flc_model, fls_model
from himos_planning.baselines import mcts_kernel as kernel
from himos_planning.baselines.mcts_numpy import ACTIONS, FORWARD, N_ACTIONS, NumpyUct  # noqa: F401 (API)
from himos_planning.baselines.mcts_tables import _F, _SUB, _SUB_DLC, _footprint_tables, _sector_tables

KERNELS = ("numba", "numpy")
# setting -> (registry name, the mcts.* field with its simulations per decision)
SETTINGS = {setting: (name, MCTS_SIMS_FIELD[name])
            for setting, name in (("default", "mcts"), ("cheap", "mcts_cheap"), ("deep", "mcts_deep"))}


class MctsPlanner(NumpyUct):
    """UCT over simulated sensing futures (module docstring); ``setting`` = 'default' | 'cheap' |
    'deep' (``mcts.sims``, ``sims_cheap`` or ``sims_deep`` simulations per decision);
    ``kernel`` = 'numba' (the compiled search) | 'numpy' (the reference it is tested against)."""

    needs_ground_truth = False
    uses_budget = False     # its controls never read the mission budget (see Planner.uses_budget)

    def __init__(self, setting: str = "default", sims: int | None = None, name: str | None = None,
                 batch: int | None = None, kernel: str = "numba"):
        if setting not in SETTINGS:
            raise ValueError(f"MCTS setting must be one of {tuple(SETTINGS)}, got {setting!r}")
        if kernel not in KERNELS:
            raise ValueError(f"MCTS kernel must be one of {KERNELS}, got {kernel!r}")
        self.kernel = kernel
        self.setting = setting
        self._sims_override = sims
        self._batch_override = batch
        self.name = name or SETTINGS[setting][0]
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
            self.sims = getattr(m, SETTINGS[self.setting][1])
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
        self._kernel_args()
        if self.kernel == "numba":
            self._warm_kernel()
        self.timings = PlannerTimings()
        self.sims_done = []
        self.decisions = 0

    def _kernel_args(self) -> None:
        """The kernel's constant inputs (tables as arrays, geometry as tuples), and a node pool."""
        def sector(t):
            length = (t["off"] < self.wsize * self.wsize).sum(axis=1).astype(np.int64)
            return (t["off"].astype(np.int64), length, t["fp"], t["dq"], t["h_fp"], t["dh"], t["f1"], t["f0"])
        self._k_fls, self._k_flc = sector(self.fls_tab), sector(self.flc_tab)
        self._k_dlc_tab = self.dlc_tab.astype(np.int64)
        self._k_buf = kernel.scratch(max(self._k_fls[0].shape[1], self._k_flc[0].shape[1]))
        self._k_dlc_geo = (self._dlc_dr.astype(np.int64), self._dlc_dc.astype(np.int64),
                           self._dlc_off.astype(np.int64), float(self._dlc_half))
        self._k_actions = np.ascontiguousarray(ACTIONS, dtype=np.float64)
        self._k_ext = np.asarray(self.extent, dtype=np.float64)
        # count mode adds at most one node per simulation; wall-clock mode grows the pool as needed
        self._k_capacity = (self.sims if self.sims > 0 else 4096) + 1
        self._tree = kernel.new_tree(self._k_capacity, self._dlc_off.size)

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

    def _warm_kernel(self) -> None:
        """Compile the kernel (or load it from numba's cache) before the first decision, so that
        no decision's time holds it: a search of zero simulations on an empty window."""
        cells = self.sink + 1
        self._w_es = np.ones(cells, dtype=_F)
        self._w_ec = np.ones(cells, dtype=_F)
        self._w_cov = np.ones(cells, dtype=bool)
        self._w_alive = np.zeros(cells, dtype=_F)
        self._es_lo = self._es_hi = self._ec_lo = self._ec_hi = _F(1.0)
        self._wx0, self._wy0 = self.extent[0], self.extent[2]
        pose = (self.extent[0] + 1e-3, self.extent[2] + 1e-3, 0.0)
        self._decide_kernel(pose, np.random.default_rng(0), time.perf_counter(), n_sims=0)

    # -- search ----------------------------------------------------------------------------------
    def _k_geo(self) -> tuple:
        """The kernel's window geometry: origin, resolution, width, sink, heading and sub-cell bins."""
        return (float(self._wx0), float(self._wy0), float(self.res), int(self.wsize), int(self.sink),
                int(self.hbins), _SUB, _SUB_DLC)

    def _run_kernel(self, n_sims: int, rng) -> int:
        geo = self._k_geo()
        window = (self._w_es, self._w_ec, self._w_cov, self._w_alive)
        bounds = (_F(self._kinv), self._es_lo, self._es_hi, self._ec_lo, self._ec_hi)
        return kernel.run_sims(self._tree, 0, n_sims, self.batch, rng, self._k_actions, float(self.dt),
                               self._k_ext, geo, int(self.depth), float(self.gamma), float(self.c_uct),
                               float(self.p_forward), float(self.w_fls), float(self.w_flc), self._k_fls,
                               self._k_flc, self._k_dlc_tab, self._k_dlc_geo, window, bounds, self._k_buf)

    def _decide_kernel(self, pose, rng, t0: float, n_sims: int | None = None) -> tuple[int, int]:
        """The compiled search: (action, simulations done); ``n_sims`` overrides ``sims``."""
        tree = self._tree
        tree[kernel.COUNT][0] = 0
        kernel.add_node(tree, pose[0], pose[1], pose[2], self._k_actions, float(self.dt), self._k_ext,
                        self._k_geo(), *self._k_dlc_geo)
        if n_sims is not None or self.sims > 0:
            done = self._run_kernel(self.sims if n_sims is None else n_sims, rng)
        else:
            done, deadline = 0, t0 + self.time_budget
            while True:
                if tree[kernel.COUNT][0] + self.batch > tree[kernel.POSE].shape[0]:
                    self._grow_tree()
                done += self._run_kernel(self.batch, rng)
                if time.perf_counter() >= deadline:
                    break
        n, w, valid = tree[kernel.N][0], tree[kernel.W][0], tree[kernel.VALID][0]
        best = max(np.flatnonzero(valid).tolist(), key=lambda a: (n[a], w[a] / max(n[a], 1.0)))
        return int(best), done

    def _grow_tree(self) -> None:
        old = self._tree
        cap = 2 * old[kernel.POSE].shape[0]
        new = kernel.new_tree(cap, self._dlc_off.size)
        k = int(old[kernel.COUNT][0])
        for a, b in zip(old[:-1], new[:-1]):
            b[:k] = a[:k]
        new[kernel.COUNT][0] = k
        self._tree = new

    def decide(self, pose, belief, seed: int) -> tuple[int, int]:
        """Run the search from ``pose``; return (action index, simulations done).  Deterministic
        in sims mode: one generator per decision, seeded with (mission seed, decision index)."""
        t0 = time.perf_counter()
        rng = np.random.default_rng([int(seed), self.decisions])
        pose = tuple(float(v) for v in np.asarray(pose, dtype=float)[:3])
        self._window(pose, belief)
        if self.kernel == "numba":
            best, done = self._decide_kernel(pose, rng, t0)
        else:
            best, _, done = self.decide_numpy(pose, rng)
        self.sims_done.append(done)
        return best, done

    def control(self, t: float, pose: np.ndarray, belief) -> np.ndarray:
        t0 = time.perf_counter()
        a, _ = self.decide(pose, belief, self.ctx.seed)
        self.decisions += 1
        self.timings.local_solve_s.append(time.perf_counter() - t0)
        return ACTIONS[a].copy()
