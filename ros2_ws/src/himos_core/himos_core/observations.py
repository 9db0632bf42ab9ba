"""The observations the sensors produce and the belief consumes (HIMoS Sec. III, Eqs. 1-2).

Plain data, float32/uint8 as on the wire: the simulator fills them from ground truth, the
belief mapper node from messages, and :meth:`himos_planning.belief.Belief.update` fuses them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ScoutingObservation", "DlcObservation", "SensorUpdate"]


@dataclass(frozen=True)
class ScoutingObservation:
    """One FLS or FLC update: cell indices, binary outcomes, distances (float32 as on the wire)."""

    sensor: str
    t: float
    pose: np.ndarray
    cells: np.ndarray      # int64 flat indices (row * width + col)
    outcomes: np.ndarray   # uint8 in {0, 1}
    distances: np.ndarray  # float32 [m]


@dataclass(frozen=True)
class DlcObservation:
    """One DLC update (Eq. 2): footprint cells, their true target states, and scoring (Eq. 4)."""

    t: float
    pose: np.ndarray
    cells: np.ndarray      # int64 flat indices
    targets: np.ndarray    # uint8 c_j per cell, noise-free
    newly_sampled: int
    sampled_total: int


@dataclass(frozen=True)
class SensorUpdate:
    fls: ScoutingObservation
    flc: ScoutingObservation
    dlc: DlcObservation
