"""Beyond the paper (issue 36, HIMoS+): a region's reward is what is left to find there.

Eq. (5) values a region by its substrate: r_i = (mu_i + beta sigma_i) lambda_i^area.  Two things
follow that a user sees at once.  Unobserved ground under the zero-mean GP is worth beta sigma
only, while an explored hard patch keeps mu area until it is reached - *whether or not its targets
are already sampled* - so the OP prefers a chain of nearby, explored, sampled-out patches to a
large unexplored area or a rich area seen at the edge of the FLS (the demo's collapse).

``global_planner.reward_mode: unsampled`` replaces the substrate value by the expected number of
targets not yet under the DLC, counted cell by cell over the region's cells j with xi_j = 0:

    E_i = sum_j  B^S_j B^C_j                 where the FLC has seen cell j (|l^C_j - l^C_0| > 0)
                 s_j kappa                   where it has not
    r_i = (E_i + beta sigma_i kappa n_i) I(v_i not in V_visit)

* ``s_j`` is the substrate estimate of an unseen cell: its own B^S_j in a micro region (the FLS
  has observed it: that is why it split) and the GP mean clip(mu_i, 0, 1) in a macro region.
* ``kappa`` is the reef's target rate per hard cell, estimated from what the FLC has seen
  (empirical Bayes): kappa = (sum_seen B^S B^C + kappa_0 n_0) / (sum_seen B^S + n_0), with the
  belief prior kappa_0 = P(c = 1 | s = 1) and n_0 = 1 pseudo-cell, so it starts at the prior and
  follows the data within a few cells.
* ``n_i`` counts the region's cells not yet under the DLC: the UCB term is the substrate
  uncertainty turned into targets, so exploration and exploitation stay in one unit.

A sampled-out patch (every cell under the DLC, or every seen cell's B^C low) is then worth ~0 and
loses its pull; an unexplored macro region is worth its area at the reef's base rate.

``gp_prior_mode: empirical`` (:func:`empirical_prior_mean`) sets the GP's constant prior mean to
the running mean of the observed substrate density instead of ``gp_prior_mean``; and
``timeout_mode: keep`` (:func:`gathered_share`) keeps a timed-out region in the OP with its
reward scaled by the share of its cells the DLC has not seen (the hierarchy drops it at its
second timeout).  All three are vectorised (bincounts over the graph's cell labels).
"""
from __future__ import annotations

import math

import numpy as np

from himos_planning.global_planner.graph import MultiResolutionGraph

__all__ = ["target_rate", "unsampled_reward", "empirical_prior_mean", "gathered_share"]

#: pseudo-cells of the target-rate prior (kappa starts at the belief prior)
KAPPA_PSEUDO_CELLS = 1.0


def _layers(belief, n_cells: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(B^C, FLC-seen mask, not-under-the-DLC mask) as flat arrays of the belief."""
    if not (hasattr(belief, "l_c") and hasattr(belief, "dlc_covered") and hasattr(belief, "params")):
        raise ValueError("reward_mode 'unsampled' needs the belief's coral layer l^C and DLC mask xi "
                         "(a Belief), not a bare substrate array")
    l_c = np.asarray(belief.l_c, dtype=np.float64).ravel()
    if l_c.shape[0] != n_cells:
        raise ValueError(f"belief has {l_c.shape[0]} cells, grid has {n_cells}")
    prior = float(belief.params.prior)
    l0 = math.log(prior / (1.0 - prior))
    seen = np.abs(l_c - np.float64(np.float32(l0))) > 1e-6
    open_ = ~np.asarray(belief.dlc_covered, dtype=bool).ravel()
    return 0.5 * (1.0 + np.tanh(0.5 * l_c)), seen, open_


def target_rate(substrate: np.ndarray, b_c: np.ndarray, seen: np.ndarray, prior: float) -> float:
    """kappa: targets per hard cell where the FLC has looked (module docstring)."""
    s = np.asarray(substrate, dtype=np.float64)[seen]
    return float((np.dot(s, np.asarray(b_c, dtype=np.float64)[seen]) + prior * KAPPA_PSEUDO_CELLS)
                 / (s.sum() + KAPPA_PSEUDO_CELLS))


def unsampled_reward(graph: MultiResolutionGraph, ids: np.ndarray, mu: np.ndarray, sigma2: np.ndarray,
                     visited: np.ndarray, belief, substrate: np.ndarray, beta: float) -> tuple[np.ndarray, float]:
    """(r_i for the regions ``ids``, kappa): the expected unsampled targets plus beta sigma kappa n
    (module docstring).  ``mu``, ``sigma2``: the GP posterior of ``ids``; ``substrate``: B^S per cell."""
    ids = np.asarray(ids, dtype=np.int64)
    n = graph.grid.size
    b_c, seen, open_ = _layers(belief, n)
    b_s = np.asarray(substrate, dtype=np.float64).ravel()
    kappa = target_rate(b_s, b_c, seen, float(belief.params.prior))
    micro = ids >= graph.n_macro
    seen_open = np.where(open_ & seen, b_s * b_c, 0.0)             # the belief's own P(c_j = 1 | z)
    unseen_open = (open_ & ~seen).astype(np.float64)
    e = np.zeros(ids.size)
    n_open = np.zeros(ids.size)
    open_f = open_.astype(np.float64)
    for label, sel, s_unseen in ((graph.micro_label, micro, None), (graph.macro_label, ~micro, mu)):
        if not sel.any():
            continue
        pick = ids[sel]
        e_seen = np.bincount(label, weights=seen_open, minlength=graph.n_all)[pick]
        if s_unseen is None:     # micro: each unseen cell at its own substrate estimate
            e_unseen = kappa * np.bincount(label, weights=unseen_open * b_s, minlength=graph.n_all)[pick]
        else:                    # macro: the GP's substrate density for the region
            e_unseen = kappa * np.clip(np.asarray(s_unseen, dtype=np.float64)[sel], 0.0, 1.0) * np.bincount(
                label, weights=unseen_open, minlength=graph.n_all)[pick]
        e[sel] = e_seen + e_unseen
        n_open[sel] = np.bincount(label, weights=open_f, minlength=graph.n_all)[pick]
    sigma = np.sqrt(np.maximum(np.asarray(sigma2, dtype=np.float64), 0.0))
    r = e + beta * sigma * kappa * n_open
    return np.where(np.asarray(visited, dtype=bool), 0.0, r), kappa


def empirical_prior_mean(rho: np.ndarray, fallback: float) -> float:
    """The GP's constant prior mean under ``gp_prior_mode: empirical``: the mean observed substrate
    density over the micro regions (the GP's training data), ``fallback`` before there is any."""
    rho = np.asarray(rho, dtype=np.float64)
    return float(np.clip(rho.mean(), 0.0, 1.0)) if rho.size else float(fallback)


def gathered_share(graph: MultiResolutionGraph, ids: np.ndarray, belief) -> np.ndarray:
    """Share of each region's cells already under the DLC (xi), for ``timeout_mode: keep``."""
    ids = np.asarray(ids, dtype=np.int64)
    covered = np.asarray(belief.dlc_covered, dtype=np.float64).ravel()
    out = np.zeros(ids.size)
    micro = ids >= graph.n_macro
    for label, sel in ((graph.micro_label, micro), (graph.macro_label, ~micro)):
        if sel.any():
            hit = np.bincount(label, weights=covered, minlength=graph.n_all)[ids[sel]]
            cells = np.bincount(label, minlength=graph.n_all)[ids[sel]]
            out[sel] = hit / np.maximum(cells, 1)
    return out
