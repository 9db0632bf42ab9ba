"""Log-odds belief maps B^S, B^C with the coral-on-hard-substrate coupling (HIMoS Sec. II-B).

State per cell (float32, row-major from the origin cell, saturated to [l_min, l_max]):

* ``l_s`` - log-odds of hard substrate from the FLS evidence (prior P(s=1) = 0.5),
* ``l_c`` - log-odds of a coral target *given hard substrate* from the FLC evidence
  (prior P(c=1 | s=1) = pi = 0.5), both updated with Eq. (3);
* ``dlc_covered`` - the history mask xi: cells the DLC has looked at.

The DLC is noise-free (Eq. 2, footnote 1): a footprint cell with a target gets
``l_c = l_s = l_max`` (a coral proves hard substrate), one without gets ``l_c = l_min``.

**Coupling.** P(c=1 | s=0) = 0, so the joint over (s, c) has three states: (0,0), (1,0), (1,1).
With A = sigma(l_s) and B = sigma(l_c), exact Bayes over that joint gives

    P(s=1 | z) = sigma(l_s + log(1 - pi) + softplus(l_c))      (FLC evidence moves s too)
    P(c=1 | z) = B * P(s=1 | z)                                 = P(c=1 | s=1, z) P(s=1 | z)

(with no FLC evidence, l_c = logit(pi) and P(s=1 | z) reduces to A).  ``substrate_prob`` is the
substrate belief B^S the global planner aggregates; ``target_prob`` is the target probability
P(c_i = 1) that the local planner thresholds at delta for sampling candidates.  The local
planner's Lambda states start from |logit B^S| (FLS) and |logit P(c=1 | z)| (FLC, ``target_logodds``;
Sec. V-B, V-D).
"""
from __future__ import annotations

import math

import numpy as np

from himos_core.params.problem import BeliefParams
from himos_core.sensors import ScoutingSensor
from himos_core.world.grid import GridSpec


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))


def _target_prob(l_c: np.ndarray, l_sub: np.ndarray) -> np.ndarray:
    """P(c=1 | z) = sigma(l_c) P(s=1 | z) from l_c and the coupled substrate log-odds."""
    return _sigmoid(l_c) * _sigmoid(l_sub)


def _target_logodds(l_c: np.ndarray, l_sub: np.ndarray) -> np.ndarray:
    """logit P(c=1 | z) from the same two layers, in log space (no underflow on sand)."""
    log_p = -np.logaddexp(0.0, -l_c) - np.logaddexp(0.0, -l_sub)       # log sigma(l_c) + log P(s=1)
    return log_p - np.log(-np.expm1(np.minimum(log_p, -1e-300)))      # log p - log(1 - p)


class Belief:
    """Belief state B_t = {B^S_t, B^C_t} plus the history mask, updated in place."""

    def __init__(self, grid: GridSpec, params: BeliefParams, fls: ScoutingSensor, flc: ScoutingSensor):
        self.grid = grid
        self.params = params
        self.fls = fls
        self.flc = flc
        prior = math.log(params.prior / (1.0 - params.prior))
        self.l_s = np.full(grid.size, prior, dtype=np.float32)
        self.l_c = np.full(grid.size, prior, dtype=np.float32)
        self.dlc_covered = np.zeros(grid.size, dtype=bool)
        self._log1m_pi = math.log(1.0 - params.prior)
        self.t = 0.0

    # -- updates ---------------------------------------------------------------------------
    def _fuse(self, layer: np.ndarray, sensor: ScoutingSensor, cells, outcomes, distances) -> None:
        delta = sensor.log_odds_increment(np.asarray(distances, dtype=np.float64), outcomes)
        p = self.params
        layer[cells] = np.clip(layer[cells] + delta.astype(np.float32), p.l_min, p.l_max)

    def update_fls(self, cells: np.ndarray, outcomes: np.ndarray, distances: np.ndarray) -> None:
        """Eq. (3) on the substrate layer for one FLS update (cells are unique)."""
        self._fuse(self.l_s, self.fls, cells, outcomes, distances)

    def update_flc(self, cells: np.ndarray, outcomes: np.ndarray, distances: np.ndarray) -> None:
        """Eq. (3) on the target layer for one FLC update."""
        self._fuse(self.l_c, self.flc, cells, outcomes, distances)

    def update_dlc(self, cells: np.ndarray, targets: np.ndarray) -> None:
        """Noise-free DLC (Eq. 2): saturate l_c (and l_s where a coral is seen); mark xi."""
        hit = np.asarray(targets, dtype=bool)
        p = self.params
        self.l_c[cells] = np.where(hit, p.l_max, p.l_min).astype(np.float32)
        self.l_s[cells[hit]] = p.l_max
        self.dlc_covered[cells] = True

    def update(self, sensors) -> None:
        """Fuse one :class:`himos_core.observations.SensorUpdate` (FLS, FLC, then DLC)."""
        self.update_fls(sensors.fls.cells, sensors.fls.outcomes, sensors.fls.distances)
        self.update_flc(sensors.flc.cells, sensors.flc.outcomes, sensors.flc.distances)
        self.update_dlc(sensors.dlc.cells, sensors.dlc.targets)
        self.t = sensors.dlc.t

    # -- derived layers ----------------------------------------------------------------------
    # Each takes an optional ``window`` (row0, row1, col0, col1) and then returns that window of
    # the layer as a 2-D array, so the local planner's snapshot costs the same on any map size.
    def _layers(self, window) -> tuple[np.ndarray, np.ndarray]:
        if window is None:
            return self.l_s, self.l_c
        r0, r1, c0, c1 = window
        shape = self.grid.shape
        return self.l_s.reshape(shape)[r0:r1, c0:c1], self.l_c.reshape(shape)[r0:r1, c0:c1]

    def substrate_logodds(self, window=None) -> np.ndarray:
        """logit P(s=1 | all evidence) = l_s + log(1 - pi) + softplus(l_c) (module docstring)."""
        l_s, l_c = self._layers(window)
        return l_s.astype(np.float64) + self._log1m_pi + np.logaddexp(0.0, l_c.astype(np.float64))

    def substrate_prob(self, window=None) -> np.ndarray:
        """B^S: P(s_i = 1 | z), float64."""
        return _sigmoid(self.substrate_logodds(window))

    def substrate_variance(self) -> np.ndarray:
        """Bernoulli variance B^S (1 - B^S) per cell, for the global planner's node statistics."""
        p = self.substrate_prob()
        return p * (1.0 - p)

    def target_prob(self, window=None) -> np.ndarray:
        """P(c_i = 1 | z) = sigma(l_c) * P(s_i = 1 | z), float64."""
        _, l_c = self._layers(window)
        return _target_prob(l_c.astype(np.float64), self.substrate_logodds(window))

    def target_logodds(self, window=None) -> np.ndarray:
        """logit P(c_i = 1 | z), float64: the log-odds of the belief the candidate map
        thresholds (Sec. V-A), so Lambda_0^FLC = |.| knows confirmed sand as well as seen coral."""
        _, l_c = self._layers(window)
        return _target_logodds(l_c.astype(np.float64), self.substrate_logodds(window))

    def planning_layers(self, window=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(substrate_logodds, target_prob, target_logodds) of a window, the substrate log-odds
        computed once: what the local planner's snapshot reads every cycle."""
        _, l_c = self._layers(window)
        l_c = l_c.astype(np.float64)
        l_sub = self.substrate_logodds(window)
        return l_sub, _target_prob(l_c, l_sub), _target_logodds(l_c, l_sub)

    def copy(self) -> "Belief":
        other = Belief.__new__(Belief)
        other.__dict__.update(self.__dict__)
        other.l_s, other.l_c, other.dlc_covered = self.l_s.copy(), self.l_c.copy(), self.dlc_covered.copy()
        return other


def occupancy_values(prob: np.ndarray) -> np.ndarray:
    """Probabilities in [0, 1] as nav_msgs/OccupancyGrid data (int8 0..100, rounded).

    NaN (no data) becomes -1, the OccupancyGrid value for unknown.
    """
    prob = np.asarray(prob, dtype=np.float64)
    out = np.rint(np.clip(prob, 0.0, 1.0) * 100.0)
    out[~np.isfinite(prob)] = -1
    return out.astype(np.int8)
