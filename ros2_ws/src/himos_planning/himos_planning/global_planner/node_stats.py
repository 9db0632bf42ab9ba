"""Probabilistic node aggregation, ``AggregateNodeStats`` (HIMoS Sec. IV-A, Alg. 1 line 6).

For every micro node v_i with region R_i:

    rho_i  = E_{j in R_i}[ B^S_j ]                 (local substrate density)
    nu_i^2 = E_{j in R_i}[ B^S_j (1 - B^S_j) ]     (observation uncertainty: Bernoulli variance)

giving the training set D = {(p_i, rho_i, nu_i^2)} of the heteroscedastic GP.  One
``np.bincount`` per statistic over the cell -> micro-region label image (no loop over cells).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from himos_planning.global_planner.graph import MultiResolutionGraph

__all__ = ["NodeStats", "aggregate_node_stats", "belief_layers"]


@dataclass(frozen=True)
class NodeStats:
    """D = {(p_i, rho_i, nu_i^2)} for the micro nodes ``ids``."""

    ids: np.ndarray        # micro node ids (ascending)
    points: np.ndarray     # p_i, (M, 2) map frame [m]
    rho: np.ndarray        # (M,)
    nu2: np.ndarray        # (M,)


def belief_layers(belief) -> tuple[np.ndarray, np.ndarray]:
    """(B^S, Var B^S) as flat float64 arrays from a :class:`Belief` or a B^S array.

    Accepts anything with ``substrate_prob()`` (the belief) or an array of B^S values (tests,
    offline tools).  The variance is the Bernoulli variance p (1 - p), as
    ``Belief.substrate_variance`` computes, from a single evaluation of B^S.
    """
    if hasattr(belief, "substrate_prob"):
        p = np.asarray(belief.substrate_prob(), dtype=np.float64).ravel()
    else:
        p = np.asarray(belief, dtype=np.float64).ravel()
    if not np.all(np.isfinite(p)) or p.size and (p.min() < 0.0 or p.max() > 1.0):
        raise ValueError("substrate belief B^S must be finite probabilities in [0, 1]")
    return p, p * (1.0 - p)


def aggregate_node_stats(graph: MultiResolutionGraph, prob: np.ndarray, variance: np.ndarray,
                         ids: np.ndarray | None = None) -> NodeStats:
    """AggregateNodeStats(V_micro, B^S): rho_i and nu_i^2 of the micro nodes ``ids``.

    ``ids`` defaults to the current V_micro.  Any node ids work (macro ids give the macro
    region means), which the tests use; the planner passes V_micro as Alg. 1 does.
    """
    if ids is None:
        ids = graph.micro_ids()
    ids = np.asarray(ids, dtype=np.int64)
    counts = graph.n_cells[ids].astype(np.float64)
    s_p = np.zeros(graph.n_all)
    s_v = np.zeros(graph.n_all)
    # the label images hold global ids, so one bincount fills the micro (or macro) slots
    for labels, wanted in ((graph.micro_label, np.any(ids >= graph.n_macro)),
                           (graph.macro_label, np.any(ids < graph.n_macro))):
        if wanted:
            s_p += np.bincount(labels, weights=prob, minlength=graph.n_all)
            s_v += np.bincount(labels, weights=variance, minlength=graph.n_all)
    rho = s_p[ids] / counts
    nu2 = s_v[ids] / counts
    return NodeStats(ids=ids, points=graph.centre[ids], rho=rho, nu2=nu2)
