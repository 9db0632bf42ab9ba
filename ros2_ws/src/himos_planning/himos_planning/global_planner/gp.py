"""Heteroscedastic substrate GP, ``TrainGP`` (HIMoS Sec. IV-B, Alg. 1 line 7).

Training set D = {(p_i, rho_i, nu_i^2)} over V_micro; observation noise R = diag(nu_1^2 ..
nu_M^2) is per node (heteroscedastic).  For every node v_i of V_opt (macro nodes included)

    mu_i      = m0 + k_i^T (K + R)^-1 (rho - m0)
    sigma_i^2 = k(p_i, p_i) - k_i^T (K + R)^-1 k_i

with a Cholesky factor of K + R (``scipy.linalg.cho_factor``); the mean uses ``cho_solve`` and
the variance one triangular solve W = L^-1 K_* (sigma^2 = k(p, p) - sum W^2, the same quantity
with half the flops of a second ``cho_solve``).  No explicit inverse is formed.

**Kernel** - squared exponential ``k(p, q) = s_f^2 exp(-|p - q|^2 / (2 l^2))`` with fixed
hyperparameters from the map scale, not fitted (fitting by marginal likelihood at every call
would cost an optimisation over ~600 points and make the reward field jump between calls):

* ``l = 4 m`` (= macro size): the 2 m micro-block substrate density of the generated reefs has
  an empirical SE correlation length of 2-8 m (median ~3.5 m: easy 4-8, medium ~3, hard ~2.5),
  so l = 4 m lets a surveyed micro region inform the adjacent, not yet split macro regions
  (correlation 0.46-0.75 at 3-5 m) without blurring neighbouring micro regions away
  (0.88 at 2 m).
* ``s_f^2 = 0.25``: the variance of a Bernoulli(0.5) - the prior belief B^S = 0.5 - and the
  largest variance a density in [0, 1] can have, so an unobserved node gets sigma = 0.5.
* **Prior mean m0 = 0** (the paper's mu = k^T (K + R)^-1 rho of Sec. IV-B; ``gp_prior_mean``).
  A node far from any data gets mu = 0 and sigma^2 = s_f^2, so unexplored regions are drawn by
  the UCB term beta sigma of Eq. (5), not by an assumed density.  (A prior mean of 0.5, the
  belief prior, was the earlier default: it made an unexplored macro node worth 2.84 instead of
  1.07 in one measured case and turned the first routes into a lawnmower over equal-valued
  macro nodes, issue 15.)  The parameter keeps m0 general: mu = m0 + k^T (K + R)^-1 (rho - m0).
* **Jitter** ``1e-8`` (= 4e-8 s_f^2) on the diagonal of K + R: nu^2 can be ~0 for regions whose
  cells are saturated at the belief bounds and two micro nodes 2 m apart give nearly collinear
  kernel rows; the jitter keeps the Cholesky factorisation positive definite and changes mu,
  sigma by O(1e-8), far below anything the reward resolves.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve, solve_triangular

__all__ = ["GPModel", "sq_exp_kernel", "train_gp"]


def _sqdist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d2 = (np.einsum("ij,ij->i", a, a)[:, None] + np.einsum("ij,ij->i", b, b)[None, :]
          - 2.0 * a @ b.T)
    return np.maximum(d2, 0.0)


def sq_exp_kernel(a: np.ndarray, b: np.ndarray, length_scale: float, signal_variance: float) -> np.ndarray:
    """k(a_i, b_j) = s_f^2 exp(-|a_i - b_j|^2 / (2 l^2)) for point sets a (n x 2), b (m x 2)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    return signal_variance * np.exp(_sqdist(a, b) * (-0.5 / (length_scale * length_scale)))


@dataclass(frozen=True)
class GPModel:
    """A trained heteroscedastic GP; :meth:`predict` gives mu, sigma^2 at any points."""

    points: np.ndarray       # training inputs p_i (M x 2)
    alpha: np.ndarray        # (K + R)^-1 (rho - m0)
    factor: tuple | None     # cho_factor of K + R (lower), None when M = 0
    length_scale: float
    signal_variance: float
    prior_mean: float

    def predict(self, points: np.ndarray, cross: np.ndarray | None = None,
                overwrite_cross: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Posterior (mu, sigma^2) at ``points`` (N x 2); sigma^2 clamped at >= 0.

        ``cross`` may pass the precomputed cross-covariance K_* = k(training, points) (M x N);
        with ``overwrite_cross`` the triangular solve may overwrite it (a Fortran-ordered float64
        array the caller no longer needs: LAPACK then works in it instead of in a copy, the same
        call on the same numbers).
        """
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        n = points.shape[0]
        if self.factor is None:
            return np.full(n, self.prior_mean), np.full(n, self.signal_variance)
        ks = cross if cross is not None else sq_exp_kernel(
            self.points, points, self.length_scale, self.signal_variance)
        mu = self.prior_mean + ks.T @ self.alpha
        lower, is_lower = self.factor
        overwrite = bool(overwrite_cross and cross is not None and ks.dtype == np.float64
                         and ks.flags.f_contiguous and ks.flags.writeable)
        w = solve_triangular(lower, ks, lower=is_lower, trans=0 if is_lower else 1, check_finite=False,
                             overwrite_b=overwrite)
        var = self.signal_variance - np.einsum("ij,ij->j", w, w)
        return mu, np.maximum(var, 0.0)


def train_gp(points: np.ndarray, rho: np.ndarray, nu2: np.ndarray, length_scale: float,
             signal_variance: float, prior_mean: float, jitter: float,
             gram: np.ndarray | None = None, overwrite_gram: bool = False) -> GPModel:
    """TrainGP(D): factor K + R + jitter I and solve for (K + R)^-1 (rho - m0).

    ``gram`` may pass the precomputed K = k(points, points) (M x M); it is not modified unless
    ``overwrite_gram`` (a contiguous float64 array the caller no longer needs: saves a copy; the
    copy would keep its memory order, and so does the factorisation in place).
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    rho = np.asarray(rho, dtype=np.float64).ravel()
    nu2 = np.asarray(nu2, dtype=np.float64).ravel()
    m = points.shape[0]
    if rho.shape[0] != m or nu2.shape[0] != m:
        raise ValueError(f"GP data sizes differ: {m} points, {rho.shape[0]} rho, {nu2.shape[0]} nu2")
    if m and (not np.all(np.isfinite(rho)) or not np.all(np.isfinite(nu2)) or nu2.min() < 0):
        raise ValueError("GP data must be finite with nu2 >= 0")
    if m == 0:
        return GPModel(points, np.zeros(0), None, length_scale, signal_variance, prior_mean)
    if gram is None:
        a = sq_exp_kernel(points, points, length_scale, signal_variance)
    elif (overwrite_gram and gram.dtype == np.float64 and gram.flags.writeable
          and (gram.flags.c_contiguous or gram.flags.f_contiguous)):
        a = gram
    else:
        a = np.array(gram, dtype=np.float64, copy=True)
    a[np.diag_indices(m)] += nu2 + jitter
    factor = cho_factor(a, lower=True, overwrite_a=True, check_finite=False)
    alpha = cho_solve(factor, rho - prior_mean, check_finite=False)
    return GPModel(points, alpha, factor, length_scale, signal_variance, prior_mean)
