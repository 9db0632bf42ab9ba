"""Probabilistic scouting sensors (HIMoS Sec. II-A, Eq. 1 and Tab. I).

The FLS observes the substrate s and the FLC the coral target c of every cell in their sector
field of view, with detection rates that degrade linearly with the normalised distance d/R:
``P_TP = 1 - a d/R`` and ``P_FP = a d/R`` (a = 0.1 for the FLS, 0.15 for the FLC).  The profiles
are known a priori, so the same object serves the simulator (drawing outcomes) and the belief
(Eq. 3 increments).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from himos_core.params import Params
from himos_core.params.problem import ScoutingSensorParams


@dataclass(frozen=True)
class ScoutingSensor:
    """A sector sensor: range R [m], half field of view [rad], error slope a."""

    name: str
    range: float
    half_fov: float
    error_slope: float

    @classmethod
    def from_params(cls, name: str, p: ScoutingSensorParams) -> "ScoutingSensor":
        return cls(name=name, range=p.range, half_fov=p.half_fov, error_slope=p.error_slope)

    def p_fp(self, d: np.ndarray) -> np.ndarray:
        """False-positive rate P(z=1 | state=0) at distance d [m] (Tab. I)."""
        return self.error_slope * np.asarray(d, dtype=float) / self.range

    def p_tp(self, d: np.ndarray) -> np.ndarray:
        """True-positive rate P(z=1 | state=1) at distance d [m] (Tab. I)."""
        return 1.0 - self.p_fp(d)

    def log_odds_increment(self, d: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Eq. (3): log [P_TP^z (1-P_TP)^(1-z)] / [P_FP^z (1-P_FP)^(1-z)], for d > 0."""
        tp, fp = self.p_tp(d), self.p_fp(d)
        hit = np.asarray(z, dtype=bool)
        return np.where(hit, np.log(tp) - np.log(fp), np.log1p(-tp) - np.log1p(-fp))

    def draw(self, state: np.ndarray, d: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One binary outcome per cell (Eq. 1), as uint8, from the seeded generator ``rng``."""
        p_one = np.where(state, self.p_tp(d), self.p_fp(d))
        return (rng.random(p_one.shape[0]) < p_one).astype(np.uint8)


def fls_model(params: Params) -> ScoutingSensor:
    return ScoutingSensor.from_params("fls", params.sensors.fls)


def flc_model(params: Params) -> ScoutingSensor:
    return ScoutingSensor.from_params("flc", params.sensors.flc)
