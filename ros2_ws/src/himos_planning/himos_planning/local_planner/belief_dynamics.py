"""Differentiable belief dynamics (HIMoS Sec. V-A, V-B, V-D).

* :func:`snapshot` - the belief snapshot of one planning cycle: the pooled active map M_act with
  Lambda_0 = |l| for FLS and FLC (Sec. V-B, V-D), and the candidate map
  m_samp = I(P(c=1) > delta) over cells the DLC has not covered (Sec. V-A).
* :func:`h_proxy` - Eq. (8), the proxy entropy of an accumulated confidence Lambda.
* :func:`p_samp` - Eq. (9), the sampling probability of a verification intensity Lambda^down.
* Eq. (6) eta(d) is :func:`himos_planning.local_planner.soft_fov.linear_eta`; Eq. (7), the
  accumulation over the horizon, is summed in :mod:`himos_planning.local_planner.objective`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from himos_planning.belief import Belief


def h_proxy(lam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (8): H(L) = ln(1 + e^L) - L sigma(L), with dH/dL and d2H/dL2.

    dH/dL = -L s (1 - s) and d2H/dL2 = s (1 - s) (L (2 s - 1) - 1), s = sigma(L).  H decreases
    for L > 0; it is convex only for L > 1.543 (where L tanh(L/2) = 1) and concave below, since
    at L = 0 it is the maximum ln 2 of the binary entropy (the paper calls it convex).
    """
    lam = np.asarray(lam, dtype=float)
    s = 0.5 * (1.0 + np.tanh(0.5 * lam))
    h = np.logaddexp(0.0, lam) - lam * s
    v = s * (1.0 - s)
    return h, -lam * v, v * (lam * (2.0 * s - 1.0) - 1.0)


def p_samp(lam_down: np.ndarray, lambda_samp: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (9): P_samp = 1 - exp(-lambda L), with its first and second derivatives."""
    e = np.exp(-lambda_samp * np.asarray(lam_down, dtype=float))
    return 1.0 - e, lambda_samp * e, -lambda_samp * lambda_samp * e


@dataclass
class Snapshot:
    """What one planning cycle optimises over, frozen at the start of the cycle."""

    act_xy: np.ndarray        # (N, 2) centres of the pooled active cells [m]
    lam0_fls: np.ndarray      # (N,) Lambda_0^FLS = mean |l^S| over each pooled cell
    lam0_flc: np.ndarray      # (N,) Lambda_0^FLC = mean |logit P(c=1)|
    cand_xy: np.ndarray       # (M,) x 2 centres of the candidate cells (fine grid)
    cand_flat: np.ndarray     # (M,) their flat indices
    pool_size: float          # side of a pooled cell [m]


def pool_mean(values: np.ndarray, shape: tuple[int, int], factor: int) -> np.ndarray:
    """Block means of a (rows, cols) layer over factor x factor blocks (edge blocks partial)."""
    rows, cols = shape
    a = values.reshape(rows, cols)
    pr, pc = -(-rows // factor), -(-cols // factor)
    padded = np.zeros((pr * factor, pc * factor))
    count = np.zeros_like(padded)
    padded[:rows, :cols] = a
    count[:rows, :cols] = 1.0
    s = padded.reshape(pr, factor, pc, factor).sum(axis=(1, 3))
    n = count.reshape(pr, factor, pc, factor).sum(axis=(1, 3))
    return s / n


def _block_window(grid, pool_factor: int, centre, radius) -> tuple[int, int, int, int]:
    """Block-aligned fine-cell window (row0, row1, col0, col1) holding every pooled block and
    every fine cell whose centre lies within ``radius`` of ``centre`` (the whole map if None)."""
    f = pool_factor
    rows, cols = grid.shape
    pr, pc = -(-rows // f), -(-cols // f)
    if centre is None or radius is None:
        return 0, rows, 0, cols
    size = grid.resolution * f
    c0 = min(max(int(math.floor((centre[0] - radius - grid.origin_x) / size)), 0), pc)
    c1 = min(max(int(math.floor((centre[0] + radius - grid.origin_x) / size)) + 1, 0), pc)
    r0 = min(max(int(math.floor((centre[1] - radius - grid.origin_y) / size)), 0), pr)
    r1 = min(max(int(math.floor((centre[1] + radius - grid.origin_y) / size)) + 1, 0), pr)
    return r0 * f, min(r1 * f, rows), c0 * f, min(c1 * f, cols)


def snapshot(belief: Belief, delta: float, pool_factor: int, centre: np.ndarray | None = None,
             radius: float | None = None) -> Snapshot:
    """Snapshot the belief for one cycle; keep only cells within ``radius`` of ``centre`` if given.

    Lambda_0 uses the coupled substrate log-odds (logit B^S) for the FLS and the log-odds of
    P(c=1 | z) - the belief that the candidate map thresholds (Sec. V-A) - for the FLC.  So a
    cell the DLC has proven counts as known to both, and confirmed sand (P(s=1) ~ 0, hence
    P(c=1) ~ 0) earns no FLC scouting reward, whereas |l^C| of P(c=1 | s=1) would still call it
    unknown (issue 15).

    Only the block-aligned window around ``centre`` is read, so the cost does not grow with the
    map (a 200 m map has 16x the cells of a 50 m one); the result equals pooling the whole map
    and then cutting the disc, in the same order.
    """
    g = belief.grid
    f = pool_factor
    r0, r1, c0, c1 = window = _block_window(g, f, centre, radius)
    sub_shape = (r1 - r0, c1 - c0)
    l_sub, p_c, l_target = belief.planning_layers(window)
    lam_s = pool_mean(np.abs(l_sub).ravel(), sub_shape, f)
    lam_c = pool_mean(np.abs(l_target).ravel(), sub_shape, f)
    size = g.resolution * f
    pr, pc = lam_s.shape
    rr, cc = np.mgrid[0:pr, 0:pc]
    rr, cc = rr + r0 // f, cc + c0 // f
    # Centre of each (possibly partial) pooled block = centre of the fine cells it covers.
    x0 = g.origin_x + g.resolution * (cc * f + np.minimum((cc + 1) * f, g.width)) / 2.0
    y0 = g.origin_y + g.resolution * (rr * f + np.minimum((rr + 1) * f, g.height)) / 2.0
    act_xy = np.stack([x0.ravel(), y0.ravel()], axis=1)
    lam_s, lam_c = lam_s.ravel(), lam_c.ravel()

    covered = belief.dlc_covered.reshape(g.shape)[r0:r1, c0:c1]
    cand = (p_c > delta) & ~covered
    rows, cols = np.nonzero(cand)
    rows, cols = rows + r0, cols + c0
    cand_flat = rows * g.width + cols
    cx, cy = g.centre_of(rows, cols)
    cand_xy = np.stack([cx, cy], axis=1).reshape(-1, 2)

    if centre is not None and radius is not None:
        keep = np.hypot(act_xy[:, 0] - centre[0], act_xy[:, 1] - centre[1]) <= radius
        act_xy, lam_s, lam_c = act_xy[keep], lam_s[keep], lam_c[keep]
        near = np.hypot(cand_xy[:, 0] - centre[0], cand_xy[:, 1] - centre[1]) <= radius
        cand_xy, cand_flat = cand_xy[near], cand_flat[near]
    return Snapshot(act_xy, lam_s, lam_c, cand_xy, cand_flat, size)
