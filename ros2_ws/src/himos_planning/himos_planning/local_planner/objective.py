"""The information part of the local cost, J_scout + J_samp (HIMoS Sec. V-E), with exact derivatives.

Over the future poses x_1..x_H of a plan (x_0 is the current pose, already observed and part of
the snapshot):

    Lambda^s_{H,i} = Lambda^s_{0,i} + sum_k eta_s(d_{k,i}) alpha^s_i(x_k)        (Eq. 7)
    J_scout = - sum_k sum_i [w_sub dH(Lambda^FLS_{k,i}) + w_search dH(Lambda^FLC_{k,i})]
            = sum_i w_sub [H(Lambda^FLS_{H,i}) - H(Lambda^FLS_{0,i})] + w_search [... FLC ...]
    J_samp  = - w_samp sum_{i in M_samp} P_samp(Lambda^down_{H,i}),
              Lambda^down_{H,i} = sum_k eta_down alpha^DLC_i(x_k)                   (Eq. 9)

(the per-step entropy reductions telescope, so only Lambda_H enters).  Each term is
phi_i(Lambda_{H,i}) with Lambda_{H,i} a sum of per-(step, cell) pair terms g_{k,i}(x_k), so

    grad_{x_k} J   = sum_i phi'_i grad g_{k,i}
    hess J         = G^T diag(phi'') G  +  blockdiag_k( sum_i phi'_i hess g_{k,i} ),

with G[i, k] = grad g_{k,i}: the exact Hessian, assembled from per-pair jets
(:mod:`soft_fov`) with one dense (3H x 3H) product, instead of differentiating a graph of
H x N sigmoid expressions.

Pairs (k, i) whose cell lies farther than ``range + cull_sigmas / gamma`` from every pose
reachable at step k (a disc of radius v_max k dt around x_0) are dropped: their alpha is below
exp(-cull_sigmas); a test checks that this changes J by less than 1e-6 relative.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from himos_core.params import Params
from himos_planning.local_planner.belief_dynamics import Snapshot, h_proxy, p_samp
from himos_planning.local_planner.soft_fov import (
    HESS_INDEX,
    Jet,
    dlc_alpha,
    geometry,
    scout_jet,
)


DERIV_THRESHOLD = 1e-10


@dataclass(frozen=True)
class _Pairs:
    k: np.ndarray     # step index 0..H-1 into the future poses x_1..x_H
    i: np.ndarray     # cell index into the snapshot arrays
    n_cells: int
    xy: np.ndarray    # (P, 2) the pairs' cell centres, gathered once per cycle

    def subset(self, keep: np.ndarray) -> "_Pairs":
        return _Pairs(self.k[keep], self.i[keep], self.n_cells, self.xy[keep])


def _pairs(cells_xy: np.ndarray, p0: np.ndarray, horizon: int, step_reach: float, sensor_reach: float,
           cull: bool) -> _Pairs:
    r = np.hypot(cells_xy[:, 0] - p0[0], cells_xy[:, 1] - p0[1])
    ks, is_ = [], []
    for k in range(horizon):
        keep = np.flatnonzero(r <= step_reach * (k + 1) + sensor_reach) if cull else np.arange(len(r))
        ks.append(np.full(keep.size, k, dtype=np.int64))
        is_.append(keep)
    i = np.concatenate(is_) if is_ else np.zeros(0, np.int64)
    return _Pairs(np.concatenate(ks) if ks else np.zeros(0, np.int64), i, len(r), cells_xy[i])


@dataclass
class Terms:
    """Values of the cost terms at one plan (for logging and tests)."""

    j_scout_fls: float
    j_scout_flc: float
    j_samp: float

    @property
    def total(self) -> float:
        return self.j_scout_fls + self.j_scout_flc + self.j_samp


class InfoObjective:
    """J_scout + J_samp for one planning cycle, as a function of the future poses (H, 3)."""

    def __init__(self, snap: Snapshot, x0: np.ndarray, horizon: int, params: Params, cull: bool = True):
        lp = params.local_planner
        self.p = lp
        self.horizon = horizon
        self.snap = snap
        s = params.sensors
        self.fls, self.flc, self.side = s.fls, s.flc, s.dlc.side
        step = params.vehicle.v_max * params.vehicle.dt
        p0 = np.asarray(x0, dtype=float)[:2]
        self.pairs_fls = _pairs(snap.act_xy, p0, horizon, step, s.fls.range + lp.cull_sigmas / lp.gamma_d, cull)
        self.pairs_flc = _pairs(snap.act_xy, p0, horizon, step, s.flc.range + lp.cull_sigmas / lp.gamma_d, cull)
        dlc_reach = math.sqrt(2.0) * (s.dlc.side / 2.0 + lp.cull_sigmas * lp.epsilon)
        self.pairs_dlc = _pairs(snap.cand_xy, p0, horizon, step, dlc_reach, cull)
        self.h0_fls = h_proxy(snap.lam0_fls)[0]
        self.h0_flc = h_proxy(snap.lam0_flc)[0]

    @property
    def n_pairs(self) -> int:
        return self.pairs_fls.k.size + self.pairs_flc.k.size + self.pairs_dlc.k.size

    # -- per-sensor pieces ---------------------------------------------------------------------
    def _jet(self, which: str, poses: np.ndarray, pairs: _Pairs, derivatives: bool) -> Jet:
        if which == "dlc":
            return self._dlc_jet(poses, pairs, derivatives)
        return self._scout_jet(poses, pairs, self.fls if which == "fls" else self.flc, derivatives)

    def _scout_jet(self, poses: np.ndarray, pairs: _Pairs, sensor, derivatives: bool) -> Jet:
        geo = geometry(poses, pairs.xy, derivatives=derivatives, step=pairs.k)
        return scout_jet(geo, sensor.range, sensor.half_fov, sensor.error_slope, self.p.gamma_d, self.p.gamma_a,
                         self.p.d_floor)

    def _dlc_jet(self, poses: np.ndarray, pairs: _Pairs, derivatives: bool) -> Jet:
        geo = geometry(poses, pairs.xy, derivatives=derivatives, step=pairs.k)
        return dlc_alpha(geo, self.side, self.p.epsilon).scale(self.p.eta_down)

    def _phi(self, which: str, lam: np.ndarray):
        """phi(Lambda_H) per cell and its derivatives, for 'fls', 'flc' or 'dlc'."""
        if which == "dlc":
            ps, d1, d2 = p_samp(lam, self.p.lambda_samp)
            w = -self.p.w_samp
            return w * ps, w * d1, w * d2
        w = self.p.w_sub if which == "fls" else self.p.w_search
        h0 = self.h0_fls if which == "fls" else self.h0_flc
        h, d1, d2 = h_proxy(lam)
        return w * (h - h0), w * d1, w * d2

    def _pieces(self, poses: np.ndarray, derivatives: bool):
        """Per sensor: J term, the pair jets (with derivatives if asked), phi', phi'', pairs.

        Derivatives are computed only for pairs whose value g = alpha eta exceeds
        DERIV_THRESHOLD: a sigmoid tail's first and second derivatives are at most gamma g and
        gamma^2 g, so the dropped pairs change the gradient and Hessian by < 1e-7 while the
        value (and so J) stays exact over every pair.
        """
        for which, pairs in (("fls", self.pairs_fls), ("flc", self.pairs_flc), ("dlc", self.pairs_dlc)):
            if pairs.k.size == 0:
                yield which, 0.0, None, None, pairs
                continue
            jet = self._jet(which, poses, pairs, derivatives=False)
            lam0 = np.zeros(pairs.n_cells) if which == "dlc" else (
                self.snap.lam0_fls if which == "fls" else self.snap.lam0_flc)
            lam = lam0 + np.bincount(pairs.i, weights=jet.val, minlength=pairs.n_cells)
            phi, d1, d2 = self._phi(which, lam)
            if derivatives:
                keep = jet.val > DERIV_THRESHOLD
                pairs = pairs.subset(keep)
                jet = self._jet(which, poses, pairs, derivatives=True) if pairs.k.size else None
            yield which, float(phi.sum()), jet, (d1, d2), pairs

    # -- public ----------------------------------------------------------------------------
    def terms(self, poses: np.ndarray) -> Terms:
        vals = {w: v for w, v, *_ in self._pieces(np.asarray(poses, dtype=float), derivatives=False)}
        return Terms(vals["fls"], vals["flc"], vals["dlc"])

    def value(self, poses: np.ndarray) -> float:
        return self.terms(poses).total

    def derivatives(self, poses: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """J, dJ/dposes (H, 3) and the exact Hessian (3H, 3H) over the flattened poses."""
        poses = np.asarray(poses, dtype=float)
        H = self.horizon
        total = 0.0
        grad = np.zeros((H, 3))
        hess = np.zeros((3 * H, 3 * H))
        blocks = np.zeros((H, 6))
        for _, val, jet, ds, pairs in self._pieces(poses, derivatives=True):
            if jet is None or jet.grad is None:
                continue
            total += val
            d1, d2 = ds
            w1 = d1[pairs.i]
            for c in range(3):
                grad[:, c] += np.bincount(pairs.k, weights=w1 * jet.grad[c], minlength=H)
            for e in range(6):
                blocks[:, e] += np.bincount(pairs.k, weights=w1 * jet.hess[e], minlength=H)
            # G^T diag(phi'') G over the cells that appear in any pair.
            used, local = np.unique(pairs.i, return_inverse=True)
            G = np.zeros((used.size, 3 * H))
            cols = 3 * pairs.k
            for c in range(3):
                G[local, cols + c] = jet.grad[c]
            hess += G.T @ (G * d2[used][:, None])
        for e, (a, b) in enumerate(HESS_INDEX):
            idx = 3 * np.arange(H)
            hess[idx + a, idx + b] += blocks[:, e]
            if a != b:
                hess[idx + b, idx + a] += blocks[:, e]
        return total, grad, hess
