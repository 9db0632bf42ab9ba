"""Precomputed sensing tables of the MCTS baseline (baselines/mcts.py): the FLS / FLC sectors and
the DLC footprint at every sub-cell position bin and heading bin, as window-flat cell offsets
with the per-cell sensor terms, stacked and padded to one length, so that a batch of simulated
steps is a handful of array operations.
"""
from __future__ import annotations

import math

import numpy as np

_SUB = 2            # sub-cell position bins per axis of the FLS / FLC tables (0.125 m)
_SUB_DLC = 4        # and of the DLC footprint tables (0.0625 m)
#: Float type of the simulated windows and tables.  float32 halves the memory traffic and makes
#: numpy's log ~5x cheaper; l stays within [l_min, l_max] = +-6.9, so exp(+-l) spans 1e-3..1e3 and
#: the 7 digits of float32 are ample for a Monte-Carlo estimate (the real belief stays float64).
_F = np.float32


def _binary_entropy(p: np.ndarray) -> np.ndarray:
    return -(p * np.log(p) + (1.0 - p) * np.log1p(-p))


def _tables_index(si, sj, hb, hbins: int, sub: int = _SUB):
    """Row of the stacked tables for sub-cell bin (si, sj) of ``sub`` x ``sub`` and heading bin
    ``hb`` (ints or integer arrays): the order in which the table builders append them."""
    return (si * sub + sj) * hbins + hb


def _sector_tables(sensor, res: float, hbins: int, width: int, sign: float) -> dict[str, np.ndarray]:
    """A sector FOV (SectorFov's hard test) at every (sub-cell bin, heading bin), stacked.

    Row ``t`` (:func:`_tables_index`) holds the window-flat cell offsets ``off`` and, per cell,
    ``fp``, ``dq = P_TP - P_FP`` (predictive P(z=1) = fp + p dq), ``h_fp`` and ``dh = H(P_TP) -
    H(P_FP)`` (I(x; z) = H(fp + p dq) - h_fp - p dh), and the multiplicative log-odds updates
    ``f1``, ``f0`` = exp(+-Eq. 3 increment) for z = 1, 0 in the exp-space window (``_window``).
    Rows are padded to the longest with offset ``width**2`` (base + offset then lands at or beyond
    the window's sink cell, see :meth:`MctsPlanner._sense`), and with terms that neither reward
    nor update: dq = dh = 0, f1 = f0 = 1.
    """
    n = int(math.ceil(sensor.range / res)) + 2
    dr, dc = np.mgrid[-n:n + 1, -n:n + 1]
    dr, dc = dr.ravel(), dc.ravel()
    cos_half = math.cos(sensor.half_fov)
    rows = []
    for si in range(_SUB):
        for sj in range(_SUB):
            px, py = (sj + 0.5) / _SUB * res, (si + 0.5) / _SUB * res
            dx, dy = (dc + 0.5) * res - px, (dr + 0.5) * res - py
            d = np.hypot(dx, dy)
            for h in range(hbins):
                th = 2.0 * math.pi * h / hbins
                fwd = dx * math.cos(th) + dy * math.sin(th)
                seen = (d <= sensor.range) & (d > 1e-9) & (fwd >= d * cos_half)
                rows.append(((dr[seen] * width + dc[seen]).astype(np.intp), d[seen]))
    k = max(o.size for o, _ in rows)
    pad = width * width
    shape = (len(rows), k)
    out = {"off": np.full(shape, pad, dtype=np.intp), "fp": np.full(shape, 0.5, dtype=_F),
           "dq": np.zeros(shape, dtype=_F), "h_fp": np.full(shape, math.log(2.0), dtype=_F),
           "dh": np.zeros(shape, dtype=_F), "f1": np.ones(shape, dtype=_F), "f0": np.ones(shape, dtype=_F)}
    for t, (off, dd) in enumerate(rows):
        tp, fp = sensor.p_tp(dd), sensor.p_fp(dd)
        m = off.size
        out["off"][t, :m] = off
        out["fp"][t, :m], out["dq"][t, :m] = fp, tp - fp
        out["h_fp"][t, :m] = _binary_entropy(fp)
        out["dh"][t, :m] = _binary_entropy(tp) - _binary_entropy(fp)
        out["f1"][t, :m] = np.exp(sign * (np.log(tp) - np.log(fp)))
        out["f0"][t, :m] = np.exp(sign * (np.log1p(-tp) - np.log1p(-fp)))
    return out


def _footprint_tables(side: float, res: float, hbins: int, width: int) -> np.ndarray:
    """DLC footprint cells (window-flat offsets) per (sub-cell bin, heading bin), _SUB_DLC bins,
    stacked and padded with offset ``width**2`` (see :func:`_sector_tables`)."""
    k = int(math.ceil(side / math.sqrt(2.0) / res)) + 1
    dr, dc = np.mgrid[-k:k + 1, -k:k + 1]
    dr, dc = dr.ravel(), dc.ravel()
    h, eps = side / 2.0, 1e-9
    rows = []
    for si in range(_SUB_DLC):
        for sj in range(_SUB_DLC):
            px, py = (sj + 0.5) / _SUB_DLC * res, (si + 0.5) / _SUB_DLC * res
            dx, dy = (dc + 0.5) * res - px, (dr + 0.5) * res - py
            for b in range(hbins):
                th = 2.0 * math.pi * b / hbins
                c, s = math.cos(th), math.sin(th)
                lon, lat = c * dx + s * dy, -s * dx + c * dy
                inside = (lon >= -h - eps) & (lon < h - eps) & (lat >= -h - eps) & (lat < h - eps)
                rows.append((dr[inside] * width + dc[inside]).astype(np.intp))
    out = np.full((len(rows), dr.size), width * width, dtype=np.intp)
    for t, off in enumerate(rows):
        out[t, :off.size] = off
    return out
