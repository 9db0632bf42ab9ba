"""Evidence that crosses a fleet's acoustic link (issue 38): compact summaries, merged once each.

A vehicle does not send grids.  It sends :class:`EvidenceSummary` frames: for one sensor update,
the cells it saw and each cell's log-likelihood increment of Eq. (3) (FLS on l^S, FLC on l^C),
or the cells its DLC covered and which of them held a target (Eq. 2), numbered per vehicle.

:class:`EvidenceLedger` merges them so that the result does not depend on the order frames
arrive in, and a frame seen twice (a retransmission after a gap) counts once: it keeps, per
cell, the *sum* of the increments of every summary applied (a set of (vehicle, sequence) numbers
says which), and saturates only when a layer is read, l = clip(l_0 + sum, l_min, l_max).  Sums
commute; clipping after every update (the lone vehicle's Belief, Eq. 3's footnote) would not.
The DLC part is a union: a covered cell stays covered, a target seen stays seen.

Size on the wire (:meth:`EvidenceSummary.n_bytes`): an 8-byte header (vehicle, sequence,
modality, count), then per cell a 4-byte index and a 2-byte increment (float16, within 1e-3 of
the float32 value for |increment| <= 2, Tab. I's largest per-sighting evidence) for the FLS/FLC,
or the index alone for the DLC with one bit of the index marking a target.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["EvidenceSummary", "EvidenceLedger", "chunk", "merged_belief", "summarise_update"]

MODALITIES = ("fls", "flc", "dlc")
HEADER_BYTES = 8


@dataclass(frozen=True)
class EvidenceSummary:
    vehicle: int
    seq: int                   # per vehicle, from 0, one per summary sent
    modality: str              # 'fls' | 'flc' | 'dlc'
    cells: np.ndarray          # flat cell indices (int64)
    values: np.ndarray         # log-likelihood increments (float16 on the wire; here float32), or DLC truth (bool)

    def n_bytes(self) -> int:
        per_cell = 4 if self.modality == "dlc" else 6
        return HEADER_BYTES + per_cell * int(self.cells.size)


def summarise_update(vehicle: int, seq: int, update, belief_like) -> list[EvidenceSummary]:
    """The three summaries of one :class:`SensorUpdate`: FLS and FLC increments (Eq. 3, the same
    likelihood ratios the belief fuses, via ``belief_like.fls`` / ``.flc`` sensor models), and the
    DLC's cells and targets.  Sequence numbers ``seq``, ``seq + 1``, ``seq + 2``."""
    out = []
    for k, (name, obs, sensor) in enumerate((("fls", update.fls, belief_like.fls), ("flc", update.flc, belief_like.flc))):
        inc = sensor.log_odds_increment(np.asarray(obs.distances, dtype=np.float64), np.asarray(obs.outcomes))
        out.append(EvidenceSummary(vehicle, seq + k, name, np.asarray(obs.cells, dtype=np.int64),
                                   np.asarray(inc, dtype=np.float16).astype(np.float32)))
    d = update.dlc
    out.append(EvidenceSummary(vehicle, seq + 2, "dlc", np.asarray(d.cells, dtype=np.int64),
                               np.asarray(d.targets, dtype=bool)))
    return out


def chunk(s: EvidenceSummary, frame_bytes: int, first_seq: int) -> list[EvidenceSummary]:
    """``s`` cut into summaries of at most ``frame_bytes`` each, numbered from ``first_seq``: a
    frame lost costs only its own cells, and each piece still merges once (module docstring)."""
    per_cell = 4 if s.modality == "dlc" else 6
    n = max(1, (int(frame_bytes) - HEADER_BYTES) // per_cell)
    if s.cells.size == 0:
        return []
    return [EvidenceSummary(s.vehicle, first_seq + i, s.modality, s.cells[a:a + n], s.values[a:a + n])
            for i, a in enumerate(range(0, int(s.cells.size), n))]


def merged_belief(own, remote: "EvidenceLedger"):
    """What a fleet vehicle plans on over a lossy link (issue 38): its own belief (every update of
    its own fused as a lone vehicle's, Eq. 3) plus the evidence the others' summaries brought,
    l = clip(l_own + sum of the remote increments), and every DLC cell seen by anyone at the
    bounds (Eq. 2).  Order-independent in the remote summaries; with none it is ``own``'s copy."""
    from himos_planning.belief import Belief

    p = own.params
    b = Belief(own.grid, p, own.fls, own.flc)
    b.t = own.t
    b.l_s = np.clip(own.l_s + remote.sums["fls"], p.l_min, p.l_max).astype(np.float32)
    b.l_c = np.clip(own.l_c + remote.sums["flc"], p.l_min, p.l_max).astype(np.float32)
    mine = own.dlc_covered                    # known from its own DLC: no remote evidence moves it
    b.l_c[mine] = own.l_c[mine]
    b.l_s[mine] = np.where(own.l_s[mine] >= p.l_max, own.l_s[mine], b.l_s[mine])
    seen = remote.covered & ~mine
    b.l_c[seen] = np.where(remote.target_seen[seen], p.l_max, p.l_min).astype(np.float32)
    b.l_s[remote.target_seen & seen] = p.l_max
    b.dlc_covered = mine | remote.covered
    return b


class EvidenceLedger:
    """The merged evidence of a fleet (module docstring)."""

    def __init__(self, n_cells: int, l0: float, l_min: float, l_max: float):
        self.l0, self.l_min, self.l_max = float(l0), float(l_min), float(l_max)
        self.sums = {m: np.zeros(n_cells, dtype=np.float64) for m in ("fls", "flc")}
        self.covered = np.zeros(n_cells, dtype=bool)
        self.target_seen = np.zeros(n_cells, dtype=bool)
        self.applied: set[tuple[int, int]] = set()

    def apply(self, s: EvidenceSummary) -> bool:
        """Merge one summary; False (and nothing changes) if it was merged before."""
        if s.modality not in MODALITIES:
            raise ValueError(f"unknown modality '{s.modality}' (known: {', '.join(MODALITIES)})")
        key = (int(s.vehicle), int(s.seq))
        if key in self.applied:
            return False
        self.applied.add(key)
        if s.modality == "dlc":
            self.covered[s.cells] = True
            self.target_seen[s.cells[np.asarray(s.values, dtype=bool)]] = True
        else:
            np.add.at(self.sums[s.modality], s.cells, np.asarray(s.values, dtype=np.float64))
        return True

    def layer(self, modality: str) -> np.ndarray:
        """The merged log-odds of ``'fls'`` (l^S) or ``'flc'`` (l^C): clip(l_0 + sum), then the DLC's
        deterministic cells at the bounds (Eq. 2: a covered cell's target state is known)."""
        l = np.clip(self.l0 + self.sums[modality], self.l_min, self.l_max)
        if modality == "flc":
            l = np.where(self.covered, np.where(self.target_seen, self.l_max, self.l_min), l)
        else:                        # a coral seen by the DLC is on hard substrate
            l = np.where(self.target_seen, self.l_max, l)
        return l
