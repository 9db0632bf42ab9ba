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

**Speed** (issue 23).  An evaluation is a value pass over every pair - what IPOPT's line search
asks for - and, for the gradient and Hessian, a derivative pass over the pairs whose value
exceeds DERIV_THRESHOLD.  IPOPT asks for the derivatives at the point whose value it has just
accepted, so the last value pass is kept and the derivative pass starts from it, reading the
geometry, the logarithms of eta and the sigmoids from it instead of computing them again; the
FLC reads its geometry from the FLS's (its pairs are a subset: the FLC's range is shorter).  The
arithmetic runs compiled (:mod:`.kernels`); numpy evaluates the transcendental functions on whole
arrays in between.  The kernels perform the floating-point operations of the Jet form in
:mod:`.soft_fov` in its order, so J, its gradient and its Hessian are bit-identical to the numpy
objective before issue 23 (tested against it), and so are missions (tested against recorded ones).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from himos_core.params import Params
from himos_planning.local_planner import kernels
from himos_planning.local_planner.belief_dynamics import Snapshot, h_proxy, p_samp
from himos_planning.local_planner.soft_fov import BEARING_FLOOR, HESS_INDEX


DERIV_THRESHOLD = 1e-10
SENSORS = ("fls", "flc", "dlc")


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


def _subset_index(sub: _Pairs, sup: _Pairs) -> np.ndarray | None:
    """Positions in ``sup`` of the pairs of ``sub`` (both over the same cells, ordered by (k, i)),
    or None if ``sub`` is not a subset of ``sup``."""
    n = sup.n_cells
    key_sup, key_sub = sup.k * n + sup.i, sub.k * n + sub.i
    if key_sub.size == 0:
        return np.zeros(0, np.int64)
    pos = np.searchsorted(key_sup, key_sub)
    if pos.size and (pos[-1] >= key_sup.size or not np.array_equal(key_sup[pos], key_sub)):
        return None
    return pos


@dataclass
class Terms:
    """Values of the cost terms at one plan (for logging and tests)."""

    j_scout_fls: float
    j_scout_flc: float
    j_samp: float

    @property
    def total(self) -> float:
        return self.j_scout_fls + self.j_scout_flc + self.j_samp


@dataclass
class _SensorPass:
    """One sensor's value pass at one plan: what J needs, and what the derivative pass reuses
    (per pair: the value g and the intermediates of F(d) or of the DLC's sigmoids)."""

    term: float                    # phi summed over the cells: this sensor's part of J
    val: np.ndarray | None         # g_{k,i} per pair (None: the sensor has no pairs)
    d1: np.ndarray | None = None   # phi'(Lambda_H) per cell
    d2: np.ndarray | None = None   # phi''(Lambda_H) per cell
    inter: tuple = ()              # scouts: (r, z, q, e, a); DLC: (sig_lon, sig_lat)


@dataclass
class _Pass:
    """The value pass of all sensors at one plan, with the geometry the derivative pass reads."""

    cos_t: np.ndarray
    sin_t: np.ndarray
    geo: dict                      # per sensor: (dx, dy, d, lon) of its geometry arrays (the FLC
                                   # usually shares the FLS's), the DLC's (lon, lat)
    sensors: dict


_EMPTY = np.zeros(0)


class InfoObjective:
    """J_scout + J_samp for one planning cycle, as a function of the future poses (H, 3)."""

    def __init__(self, snap: Snapshot, x0: np.ndarray, horizon: int, params: Params, cull: bool = True):
        lp = self.p = params.local_planner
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
        # Where each sensor's pairs sit in the geometry arrays of the value pass: the FLS's own;
        # the FLC's pairs within the FLS's (same cells, shorter range), or its own geometry if not.
        self._geo_index = {"fls": np.arange(self.pairs_fls.k.size), "dlc": np.arange(self.pairs_dlc.k.size)}
        flc_in_fls = _subset_index(self.pairs_flc, self.pairs_fls)
        self._flc_own_geometry = flc_in_fls is None
        self._geo_index["flc"] = np.arange(self.pairs_flc.k.size) if flc_in_fls is None else flc_in_fls
        # Scratch for assembling G^T diag(phi'') G (kernels.assemble leaves it cleared).
        self._seen = np.zeros(snap.act_xy.shape[0] + snap.cand_xy.shape[0] + 1, dtype=np.bool_)
        self._local = np.zeros(self._seen.size, dtype=np.int64)
        self._last: tuple[bytes, _Pass] | None = None    # the last value pass (module docstring)

    @property
    def n_pairs(self) -> int:
        return self.pairs_fls.k.size + self.pairs_flc.k.size + self.pairs_dlc.k.size

    # -- per-sensor pieces ---------------------------------------------------------------------
    def _pairs_of(self, which: str) -> _Pairs:
        return {"fls": self.pairs_fls, "flc": self.pairs_flc, "dlc": self.pairs_dlc}[which]

    def _sensor(self, which: str):
        return self.fls if which == "fls" else self.flc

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

    @staticmethod
    def _geometry(poses, cos_t, sin_t, pairs: _Pairs, lateral: bool) -> tuple:
        n = pairs.k.size
        dx, dy, d, lon = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        lat = np.empty(n) if lateral else _EMPTY
        kernels.pair_geometry(poses, cos_t, sin_t, pairs.xy, pairs.k, BEARING_FLOOR * BEARING_FLOOR,
                              dx, dy, d, lon, lat)
        return (dx, dy, d, lon, lat) if lateral else (dx, dy, d, lon)

    def _scout_value(self, which: str, geo: tuple) -> _SensorPass:
        """Eqs. (6, 7) for a sector sensor: g = F(d) B(cos phi) per pair, then phi(Lambda_H)."""
        lp, sensor, pairs = self.p, self._sensor(which), self._pairs_of(which)
        g = self._geo_index[which]
        n = g.size
        gain, floor, R = lp.gamma_d, lp.d_floor, sensor.range
        r, z, arg_a, arg_b = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        cos_beta = float(np.cos(sensor.half_fov))
        kernels.scout_pre(geo[2], geo[3], g, R, gain, floor * floor, floor > 0.0, 0.5 * -gain, 0.5 * lp.gamma_a,
                          cos_beta, r, z, arg_a, arg_b)
        q, neg_q = np.empty(n), np.empty(n)
        kernels.scout_mid(np.logaddexp(0.0, z), R, gain, sensor.error_slope / R, q, neg_q)
        e, a, val, lam = np.empty(n), np.empty(n), np.empty(n), np.empty(pairs.n_cells)
        lam0 = self.snap.lam0_fls if which == "fls" else self.snap.lam0_flc
        kernels.scout_post(np.log1p(neg_q), np.log(q), np.tanh(arg_a), np.tanh(arg_b), pairs.i, lam0, e, a, val, lam)
        phi, d1, d2 = self._phi(which, lam)
        return _SensorPass(float(phi.sum()), val, d1, d2, (r, z, q, e, a))

    def _dlc_value(self, geo: tuple) -> _SensorPass:
        """Eqs. (9, 10): g = alpha^DLC eta_down per pair, then phi(Lambda^down_H)."""
        lp, pairs = self.p, self.pairs_dlc
        n = pairs.k.size
        lon, lat = geo
        eps = lp.epsilon
        arg_lon, arg_lat = np.empty(n), np.empty(n)
        kernels.dlc_pre(lon, lat, (eps / 4.0) ** 2, 0.5 * (-1.0 / eps), self.side / 2.0, arg_lon, arg_lat)
        sig_lon, sig_lat, val, lam = np.empty(n), np.empty(n), np.empty(n), np.empty(pairs.n_cells)
        kernels.dlc_post(np.tanh(arg_lon), np.tanh(arg_lat), lp.eta_down, pairs.i, pairs.n_cells,
                         sig_lon, sig_lat, val, lam)
        phi, d1, d2 = self._phi("dlc", lam)
        return _SensorPass(float(phi.sum()), val, d1, d2, (sig_lon, sig_lat))

    def _value_pass(self, poses: np.ndarray) -> _Pass:
        """Every sensor's value pass at ``poses``; the last one is kept (module docstring)."""
        key = poses.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        # an own writable C-ordered copy: IPOPT's iterates arrive as read-only views of CasADi's
        # buffers, which numba would compile a second variant of the kernels for
        poses = np.array(poses, dtype=np.float64, order="C")
        cos_t, sin_t = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        geo: dict[str, tuple] = {}
        sensors: dict[str, _SensorPass] = {}
        for which in SENSORS:
            pairs = self._pairs_of(which)
            if pairs.k.size == 0:
                sensors[which] = _SensorPass(0.0, None)
            elif which == "dlc":
                geo[which] = self._geometry(poses, cos_t, sin_t, pairs, True)[3:]
                sensors[which] = self._dlc_value(geo[which])
            else:
                share = which == "flc" and not self._flc_own_geometry
                geo[which] = geo["fls"] if share else self._geometry(poses, cos_t, sin_t, pairs, False)
                sensors[which] = self._scout_value(which, geo[which])
        out = _Pass(cos_t, sin_t, geo, sensors)
        self._last = (key, out)
        return out

    def _jets(self, which: str, vp: _Pass, idx: np.ndarray) -> np.ndarray:
        """(9, P) gradient and Hessian rows of g over the pairs ``idx`` (kernels.scout_jets /
        dlc_jets: the Jet form of soft_fov, bit for bit)."""
        lp, sp, pairs = self.p, vp.sensors[which], self._pairs_of(which)
        out = np.empty((9, idx.size))
        if which == "dlc":
            lon, lat = vp.geo["dlc"]
            kernels.dlc_jets(idx, pairs.k, vp.cos_t, vp.sin_t, lon, lat, *sp.inter, (lp.epsilon / 4.0) ** 2,
                             -1.0 / lp.epsilon, lp.eta_down, out)
            return out
        sensor = self._sensor(which)
        r, z, q, e, a = sp.inter
        g = self._geo_index[which]
        dx, dy, d, lon = vp.geo[which]
        arg_c1, arg_b = np.empty(idx.size), np.empty(idx.size)
        kernels.scout_deriv_pre(idx, g, z, lon, d, 0.5 * lp.gamma_a, float(np.cos(sensor.half_fov)), arg_c1, arg_b)
        floor = lp.d_floor
        kernels.scout_jets(idx, g, pairs.k, vp.cos_t, vp.sin_t, dx, dy, d, lon, r, q, e, a, np.tanh(arg_c1),
                           np.tanh(arg_b), BEARING_FLOOR * BEARING_FLOOR, lp.gamma_d, floor * floor, floor > 0.0,
                           sensor.error_slope / sensor.range, lp.gamma_a, out)
        return out

    # -- public ----------------------------------------------------------------------------
    def terms(self, poses: np.ndarray) -> Terms:
        s = self._value_pass(np.asarray(poses, dtype=float)).sensors
        return Terms(s["fls"].term, s["flc"].term, s["dlc"].term)

    def value(self, poses: np.ndarray) -> float:
        return self.terms(poses).total

    def derivatives(self, poses: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """J, dJ/dposes (H, 3) and the exact Hessian (3H, 3H) over the flattened poses.

        grad_{x_k} J = sum_i phi'_i grad g_{k,i};  hess J = G^T diag(phi'') G + blockdiag_k(sum_i
        phi'_i hess g_{k,i}), G[i, 3k + c] = d g_{k,i} / d x_k[c] (module docstring).

        Derivatives are computed only for pairs whose value g = alpha eta exceeds
        DERIV_THRESHOLD: a sigmoid tail's first and second derivatives are at most gamma g and
        gamma^2 g, so the dropped pairs change the gradient and Hessian by < 1e-7 while the
        value (and so J) stays exact over every pair.
        """
        poses = np.asarray(poses, dtype=float)
        H = self.horizon
        total = 0.0
        hess = np.zeros((3 * H, 3 * H))
        sums = np.zeros((9, H))          # per step: grad rows 0-2, Hessian blocks rows 3-8
        vp = self._value_pass(poses)
        for which, sp in vp.sensors.items():
            if sp.val is None:
                continue
            idx = np.flatnonzero(sp.val > DERIV_THRESHOLD)
            if idx.size == 0:
                continue
            total += sp.term
            pairs = self._pairs_of(which)
            jets = self._jets(which, vp, idx)
            G, used = kernels.assemble(idx, pairs.k, pairs.i, jets, sp.d1, H, pairs.n_cells, sums,
                                       self._seen, self._local)
            hess += G.T @ (G * sp.d2[used][:, None])
        grad = np.ascontiguousarray(sums[:3].T)
        idx = 3 * np.arange(H)
        for e, (a, b) in enumerate(HESS_INDEX):
            hess[idx + a, idx + b] += sums[3 + e]
            if a != b:
                hess[idx + b, idx + a] += sums[3 + e]
        return total, grad, hess
