"""Node reward, ``CalcInfoReward`` (HIMoS Sec. IV-C, Eq. 5, Alg. 1 lines 8-9).

    r_i = (mu_i + beta sigma_i) * lambda_i^area * I(v_i not in V_visit)

* mu_i is clipped to [0, 1] first: it estimates a substrate *density*, and the GP mean can
  overshoot slightly around sharp reef edges; a negative UCB score would make a node a cost.
* lambda_i^area = area_i / micro_size^2: a full micro node has lambda = 1, a full macro node 4,
  a partial region at the map edge proportionally less - the reward is per unit of seabed, so
  one macro node is worth what its four micro children would be under the same prediction.
"""
from __future__ import annotations

import numpy as np

__all__ = ["area_weight", "calc_info_reward"]


def area_weight(area: np.ndarray, micro_size: float) -> np.ndarray:
    """lambda^area = area / micro_size^2 (micro node 1, macro node 4)."""
    return np.asarray(area, dtype=np.float64) / (micro_size * micro_size)


def calc_info_reward(mu: np.ndarray, sigma2: np.ndarray, area: np.ndarray, visited: np.ndarray,
                     beta: float, micro_size: float) -> np.ndarray:
    """Eq. (5) for every node; ``visited`` is a boolean mask (I(v_i not visited) = ~visited)."""
    mu = np.clip(np.asarray(mu, dtype=np.float64), 0.0, 1.0)
    sigma = np.sqrt(np.maximum(np.asarray(sigma2, dtype=np.float64), 0.0))
    r = (mu + beta * sigma) * area_weight(area, micro_size)
    return np.where(np.asarray(visited, dtype=bool), 0.0, r)
