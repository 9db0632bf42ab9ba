"""Compiled arithmetic of the local objective (numba), bit-identical to the numpy Jet form.

J_info and its derivatives (objective.py, Sec. V-B..V-E) are sums over a few thousand (step,
cell) pairs of short chains of arithmetic and a few transcendental functions.  Evaluated as
numpy expressions, each of the ~100 operations of a derivative pass is one pass over the pairs
plus the call overhead of a ufunc, which at this size costs more than the arithmetic.  Here each
chain is one loop over the pairs.

**Bit-identical.**  The loops perform the floating-point operations of the numpy expressions in
:mod:`.soft_fov` (the Jet form the tests compare with) in the same order, with the same Python
float constants; +, -, *, / and sqrt are correctly rounded in IEEE 754, so every value is the
same to the last bit.  Two things would break that and are avoided: contraction into fused
multiply-adds and reassociation (numba does neither without ``fastmath``; a test checks the
machine code has no FMA), and transcendental functions - numpy evaluates exp, log, log1p and tanh
with its own SIMD kernels, whose last bits differ from the C library that compiled code calls.
So the kernels stop before every such function, numpy evaluates it on the whole array, and the
next kernel continues (``pre`` / ``mid`` / ``post``).  Sums over pairs (the Lambda_H of Eq. 7 and
the per-step gradient sums) run in pair order from 0.0, as ``np.bincount`` does.  Terms that are
structural zeros of the geometry jets (grad d has no theta entry, hess lon only three entries)
are left out: they change no non-zero value, at most the sign of a zero, which the sums erase.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

_JIT = dict(cache=True, error_model="numpy")   # error_model: IEEE results (inf/nan), no exceptions


# -- value pass -----------------------------------------------------------------------------------
@nb.njit(**_JIT)
def pair_geometry(poses, cos_t, sin_t, cells, step, d0sq, dx, dy, d, lon, lat):
    """soft_fov.geometry (``step`` form), value part: dx, dy, d, lon (and lat if it has room)."""
    with_lat = lat.size > 0
    for p in range(step.size):
        k = step[p]
        c, s = cos_t[k], sin_t[k]
        x = cells[p, 0] - poses[k, 0]
        y = cells[p, 1] - poses[k, 1]
        dx[p], dy[p] = x, y
        d[p] = math.sqrt(x * x + y * y + d0sq)
        lon[p] = x * c + y * s
        if with_lat:
            lat[p] = -x * s + y * c


@nb.njit(**_JIT)
def scout_pre(d, lon, g, range_m, gain, fsq, has_floor, half_neg_gain, half_gain_a, cos_beta, r, z, arg_a, arg_b):
    """soft_fov._range_eta_value and scout_value up to the first transcendental function:
    r = sqrt(d^2 + floor^2), z = gamma_d (R - r), and the arguments of the two sigmoids' tanh.
    ``g``: index of each pair in the geometry arrays (the FLC reads the FLS's)."""
    for p in range(g.size):
        j = g[p]
        dj = d[j]
        rj = math.sqrt(dj * dj + fsq) if has_floor else dj
        r[p] = rj
        z[p] = gain * (range_m - rj)
        arg_a[p] = half_neg_gain * (dj - range_m)
        arg_b[p] = half_gain_a * (lon[j] / dj - cos_beta)


@nb.njit(**_JIT)
def scout_mid(softplus_z, range_m, gain, k, q, neg_q):
    """c = R - softplus(z) / gamma_d (the soft clamp), q = k c, and -q for log1p."""
    for p in range(q.size):
        qp = k * (range_m - softplus_z[p] / gain)
        q[p] = qp
        neg_q[p] = -qp


@nb.njit(**_JIT)
def scout_post(log1p_neg_q, log_q, tanh_a, tanh_b, cell, lam0, e, a, val, lam):
    """eta = log1p(-q) - log(q) (Eq. 6), the sigmoids, g = F(d) B(cos phi) per pair, and
    Lambda_H = Lambda_0 + sum of g over each cell's pairs (Eq. 7)."""
    acc = np.zeros(lam0.size)
    for p in range(val.size):
        ep = log1p_neg_q[p] - log_q[p]
        ap = 0.5 * (1.0 + tanh_a[p])
        b = 0.5 * (1.0 + tanh_b[p])
        e[p], a[p] = ep, ap
        v = ap * ep * b
        val[p] = v
        acc[cell[p]] += v
    for i in range(lam0.size):
        lam[i] = lam0[i] + acc[i]


@nb.njit(**_JIT)
def dlc_pre(lon, lat, s2, half_gain, half, arg_lon, arg_lat):
    """soft_fov.dlc_alpha up to its tanh: the arguments of sigma((L/2 - |d|) / eps), |d| smoothed."""
    for p in range(lon.size):
        arg_lon[p] = half_gain * (math.sqrt(lon[p] * lon[p] + s2) - half)
        arg_lat[p] = half_gain * (math.sqrt(lat[p] * lat[p] + s2) - half)


@nb.njit(**_JIT)
def dlc_post(tanh_lon, tanh_lat, eta, cell, n_cells, sig_lon, sig_lat, val, lam):
    """alpha^DLC eta_down per pair (Eq. 10) and Lambda^down_H per cell (Eq. 9, from 0)."""
    acc = np.zeros(n_cells)
    for p in range(val.size):
        a = 0.5 * (1.0 + tanh_lon[p])
        b = 0.5 * (1.0 + tanh_lat[p])
        sig_lon[p], sig_lat[p] = a, b
        v = a * b * eta
        val[p] = v
        acc[cell[p]] += v
    for i in range(n_cells):
        lam[i] = 0.0 + acc[i]


# -- derivative pass ------------------------------------------------------------------------------
@nb.njit(**_JIT)
def scout_deriv_pre(idx, g, z, lon, d, half_gain_a, cos_beta, arg_c1, arg_b):
    """The two tanh arguments of the derivative pass: sigma(z) of the soft clamp's derivative,
    and the bearing sigmoid at cos phi = lon * (1 / d) (the Jet product, not lon / d)."""
    for p in range(idx.size):
        j = idx[p]
        m = g[j]
        arg_c1[p] = 0.5 * z[j]
        arg_b[p] = half_gain_a * (lon[m] * (1.0 / d[m]) - cos_beta)


@nb.njit(**_JIT)
def scout_jets(idx, g, step, cos_t, sin_t, dx, dy, d, lon, r, q, e, a, tanh_c1, tanh_b,
               d0sq, gain, fsq, has_floor, k, gain_a, out):
    """Gradient and Hessian of F(d) B(cos phi) per kept pair: soft_fov.scout_grad_hess (the Jet
    form of geometry() and scout_jet()), stacked (9, P) as rows grad 0-2, hess 0-5 (HESS_INDEX)."""
    neg_gain = -gain
    neg_k = -k
    kk = k * k
    for p in range(idx.size):
        jj = idx[p]
        m = g[jj]
        c, s = cos_t[step[jj]], sin_t[step[jj]]
        x, y, dj, lon_v = dx[m], dy[m], d[m], lon[m]
        lat_v = -x * s + y * c
        inv_d = 1.0 / dj
        inv_d3 = inv_d * inv_d * inv_d
        gd0, gd1 = -x * inv_d, -y * inv_d
        hd0 = (y * y + d0sq) * inv_d3
        hd1 = -x * y * inv_d3
        hd3 = (x * x + d0sq) * inv_d3
        k1, k2 = -inv_d * inv_d, 2.0 * inv_d3
        gi0, gi1 = gd0 * k1, gd1 * k1
        hi0 = hd0 * k1 + gd0 * gd0 * k2
        hi1 = hd1 * k1 + gd0 * gd1 * k2
        hi3 = hd3 * k1 + gd1 * gd1 * k2
        mc, ms = -c, -s
        cg0 = mc * inv_d + gi0 * lon_v
        cg1 = ms * inv_d + gi1 * lon_v
        cg2 = lat_v * inv_d
        ch0 = hi0 * lon_v + (mc * gi0 + mc * gi0)
        ch1 = hi1 * lon_v + (mc * gi1 + ms * gi0)
        ch2 = s * inv_d + lat_v * gi0
        ch3 = hi3 * lon_v + (ms * gi1 + ms * gi1)
        ch4 = mc * inv_d + lat_v * gi1
        ch5 = -lon_v * inv_d
        # F, F', F'' (soft_fov._range_eta_derivs)
        rj, qj, ej, aj = r[jj], q[jj], e[jj], a[jj]
        a1 = neg_gain * aj * (1.0 - aj)
        a2 = neg_gain * a1 * (1.0 - 2.0 * aj)
        if has_floor:
            r1 = dj / rj
            r2 = fsq / (rj * rj * rj)
        else:
            r1, r2 = 1.0, 0.0
        c1 = 0.5 * (1.0 + tanh_c1[p])
        c2 = neg_gain * c1 * (1.0 - c1)
        f1 = neg_k / (1.0 - qj) - k / qj
        f2 = kk * (1.0 / (qj * qj) - 1.0 / ((1.0 - qj) * (1.0 - qj)))
        u1 = c1 * r1
        e1 = f1 * u1
        e2 = f2 * u1 * u1 + f1 * (c2 * r1 * r1 + c1 * r2)
        F = aj * ej
        F1 = a1 * ej + aj * e1
        F2 = a2 * ej + 2.0 * a1 * e1 + aj * e2
        # B, B', B'' (soft_fov._sigmoid3)
        B = 0.5 * (1.0 + tanh_b[p])
        B1 = gain_a * B * (1.0 - B)
        B2 = gain_a * B1 * (1.0 - 2.0 * B)
        wdd, wdc, wcc, wd, wc = F2 * B, F1 * B1, F * B2, F1 * B, F * B1
        out[0, p] = gd0 * wd + cg0 * wc
        out[1, p] = gd1 * wd + cg1 * wc
        out[2, p] = cg2 * wc
        out[3, p] = cg0 * cg0 * wcc + ch0 * wc + (gd0 * gd0 * wdd + (gd0 * cg0 + cg0 * gd0) * wdc + hd0 * wd)
        out[4, p] = cg0 * cg1 * wcc + ch1 * wc + (gd0 * gd1 * wdd + (gd0 * cg1 + cg0 * gd1) * wdc + hd1 * wd)
        out[5, p] = cg0 * cg2 * wcc + ch2 * wc + gd0 * cg2 * wdc
        out[6, p] = cg1 * cg1 * wcc + ch3 * wc + (gd1 * gd1 * wdd + (gd1 * cg1 + cg1 * gd1) * wdc + hd3 * wd)
        out[7, p] = cg1 * cg2 * wcc + ch4 * wc + gd1 * cg2 * wdc
        out[8, p] = cg2 * cg2 * wcc + ch5 * wc


@nb.njit(**_JIT)
def dlc_jets(idx, step, cos_t, sin_t, lon, lat, sig_lon, sig_lat, s2, gain, eta, out):
    """Gradient and Hessian of alpha^DLC eta_down per kept pair: soft_fov.dlc_alpha's Jet form
    (soft_abs and sigmoid_of by compose, then the product rule, then the scale), with the lon and
    lat jets of geometry(): grad lon = (-c, -s, lat), hess lon = (0, 0, s, 0, -c, -lon),
    grad lat = (s, -c, -lon), hess lat = (0, 0, c, 0, s, -lat)."""
    gg = gain * gain
    for p in range(idx.size):
        j = idx[p]
        c, s = cos_t[step[j]], sin_t[step[j]]
        lo, la = lon[j], lat[j]
        mc, mlo = -c, -lo
        # soft_abs(lon) = sqrt(lon^2 + s2)
        rl = math.sqrt(lo * lo + s2)
        d1, d2 = lo / rl, s2 / (rl * rl * rl)
        u0, u1, u2 = mc * d1, -s * d1, la * d1
        v0 = mc * mc * d2
        v1 = mc * -s * d2
        v2 = s * d1 + mc * la * d2
        v3 = -s * -s * d2
        v4 = mc * d1 + -s * la * d2
        v5 = mlo * d1 + la * la * d2
        # sigmoid_of(., -1/eps, L/2)
        sa = sig_lon[j]
        ds, dss = gain * sa * (1.0 - sa), gg * sa * (1.0 - sa) * (1.0 - 2.0 * sa)
        ag0, ag1, ag2 = u0 * ds, u1 * ds, u2 * ds
        ah0 = v0 * ds + u0 * u0 * dss
        ah1 = v1 * ds + u0 * u1 * dss
        ah2 = v2 * ds + u0 * u2 * dss
        ah3 = v3 * ds + u1 * u1 * dss
        ah4 = v4 * ds + u1 * u2 * dss
        ah5 = v5 * ds + u2 * u2 * dss
        # soft_abs(lat)
        rt = math.sqrt(la * la + s2)
        d1, d2 = la / rt, s2 / (rt * rt * rt)
        u0, u1, u2 = s * d1, mc * d1, mlo * d1
        v0 = s * s * d2
        v1 = s * mc * d2
        v2 = c * d1 + s * mlo * d2
        v3 = mc * mc * d2
        v4 = s * d1 + mc * mlo * d2
        v5 = -la * d1 + mlo * mlo * d2
        sb = sig_lat[j]
        ds, dss = gain * sb * (1.0 - sb), gg * sb * (1.0 - sb) * (1.0 - 2.0 * sb)
        bg0, bg1, bg2 = u0 * ds, u1 * ds, u2 * ds
        bh0 = v0 * ds + u0 * u0 * dss
        bh1 = v1 * ds + u0 * u1 * dss
        bh2 = v2 * ds + u0 * u2 * dss
        bh3 = v3 * ds + u1 * u1 * dss
        bh4 = v4 * ds + u1 * u2 * dss
        bh5 = v5 * ds + u2 * u2 * dss
        # product rule, then the scale by eta_down
        out[0, p] = (ag0 * sb + bg0 * sa) * eta
        out[1, p] = (ag1 * sb + bg1 * sa) * eta
        out[2, p] = (ag2 * sb + bg2 * sa) * eta
        out[3, p] = (ah0 * sb + bh0 * sa + (ag0 * bg0 + ag0 * bg0)) * eta
        out[4, p] = (ah1 * sb + bh1 * sa + (ag0 * bg1 + ag1 * bg0)) * eta
        out[5, p] = (ah2 * sb + bh2 * sa + (ag0 * bg2 + ag2 * bg0)) * eta
        out[6, p] = (ah3 * sb + bh3 * sa + (ag1 * bg1 + ag1 * bg1)) * eta
        out[7, p] = (ah4 * sb + bh4 * sa + (ag1 * bg2 + ag2 * bg1)) * eta
        out[8, p] = (ah5 * sb + bh5 * sa + (ag2 * bg2 + ag2 * bg2)) * eta


@nb.njit(**_JIT)
def assemble(idx, step, cell, jets, d1, horizon, n_cells, sums, seen, local):
    """Per-step sums of phi'_i times the 9 jet rows (np.bincount order: pairs in order, from 0.0)
    into ``sums`` (9, H), and G[local cell, 3 k + c] = grad g for G^T diag(phi'') G.

    Returns (G, used): the rows of G are the cells with a kept pair, ascending (np.unique's)."""
    part = np.zeros((9, horizon))
    for p in range(idx.size):
        j = idx[p]
        w = d1[cell[j]]
        k = step[j]
        for row in range(9):
            part[row, k] += w * jets[row, p]
        seen[cell[j]] = True
    for row in range(9):
        for k in range(horizon):
            sums[row, k] += part[row, k]
    n_used = 0
    for i in range(n_cells):
        if seen[i]:
            local[i] = n_used
            n_used += 1
    used = np.empty(n_used, dtype=np.int64)
    for i in range(n_cells):
        if seen[i]:
            used[local[i]] = i
            seen[i] = False                 # leave the scratch mask clean for the next sensor
    G = np.zeros((n_used, 3 * horizon))
    for p in range(idx.size):
        j = idx[p]
        row, col = local[cell[j]], 3 * step[j]
        G[row, col] = jets[0, p]
        G[row, col + 1] = jets[1, p]
        G[row, col + 2] = jets[2, p]
    return G, used


_WARM = False


def warm_up() -> None:
    """Compile the kernels, or load them from numba's cache (~0.5 s once per process), on
    one-pair inputs of the production types, so that the first planning cycle does not pay it."""
    global _WARM
    if _WARM:
        return
    f, i = np.ones(1), np.zeros(1, dtype=np.int64)
    poses, cells = np.ones((1, 3)), np.ones((1, 2))
    out9 = np.empty((9, 1))
    pair_geometry(poses, f, f, cells, i, 0.0, np.empty(1), np.empty(1), np.empty(1), np.empty(1), np.empty(1))
    pair_geometry(poses, f, f, cells, i, 0.0, np.empty(1), np.empty(1), np.empty(1), np.empty(1), np.zeros(0))
    scout_pre(f, f, i, 1.0, 1.0, 1.0, True, 1.0, 1.0, 0.5, np.empty(1), np.empty(1), np.empty(1), np.empty(1))
    scout_mid(f, 2.0, 1.0, 0.1, np.empty(1), np.empty(1))
    scout_post(f, f, f, f, i, f, np.empty(1), np.empty(1), np.empty(1), np.empty(1))
    dlc_pre(f, f, 0.1, -5.0, 0.5, np.empty(1), np.empty(1))
    dlc_post(f, f, 1.0, i, 1, np.empty(1), np.empty(1), np.empty(1), np.empty(1))
    scout_deriv_pre(i, i, f, f, f, 1.0, 0.5, np.empty(1), np.empty(1))
    scout_jets(i, i, i, f, f, f, f, f, f, f, f * 0.1, f, f, f, f, 0.0, 1.0, 1.0, True, 0.1, 1.0, out9)
    dlc_jets(i, i, f, f, f, f, f * 0.5, f * 0.5, 0.1, -10.0, 1.0, out9)
    assemble(i, i, i, out9, f, 1, 1, np.zeros((9, 1)), np.zeros(1, dtype=np.bool_), np.zeros(1, dtype=np.int64))
    _WARM = True
