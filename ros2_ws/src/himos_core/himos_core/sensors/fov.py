"""Which grid cells a sensor sees from a pose (hard FOV geometry, HIMoS Sec. II-A).

A cell is inside a sector FOV when its centre lies within range R and within the half-angle of
the heading; inside the DLC footprint when its centre lies in the 1 m square centred under the
vehicle and aligned with its heading.  Both precompute the integer cell offsets of a bounding
disc once per grid, so one query is a handful of vectorised numpy operations over ~2000
candidates (no Python loop over cells).
"""
from __future__ import annotations

import math

import numpy as np

from himos_core.world.grid import GridSpec


def _disc_offsets(radius_cells: float) -> tuple[np.ndarray, np.ndarray]:
    n = int(math.ceil(radius_cells)) + 1
    dr, dc = np.mgrid[-n:n + 1, -n:n + 1]
    keep = (dr * dr + dc * dc) <= (radius_cells + 1.5) ** 2
    return dr[keep].astype(np.int64), dc[keep].astype(np.int64)


class _OffsetQuery:
    """Candidate cells around the vehicle's cell, in a fixed (row-major offset) order."""

    def __init__(self, grid: GridSpec, radius: float):
        self.grid = grid
        self._dr, self._dc = _disc_offsets(radius / grid.resolution)

    def _candidates(self, pose: np.ndarray):
        g = self.grid
        r0, c0 = g.cell_of(pose[0], pose[1])
        rows = r0 + self._dr
        cols = c0 + self._dc
        inside = g.contains(rows, cols)
        rows, cols = rows[inside], cols[inside]
        cx, cy = g.centre_of(rows, cols)
        return rows, cols, cx - pose[0], cy - pose[1]


class SectorFov(_OffsetQuery):
    """Sector field of view of range ``range`` [m] and half-angle ``half_fov`` [rad]."""

    def __init__(self, grid: GridSpec, range: float, half_fov: float):
        super().__init__(grid, range)
        self.range = range
        self.cos_half = math.cos(half_fov)

    def cells(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat indices (row * width + col) of the visible cells and their distances d > 0 [m]."""
        rows, cols, dx, dy = self._candidates(pose)
        d = np.hypot(dx, dy)
        forward = dx * math.cos(pose[2]) + dy * math.sin(pose[2])
        seen = (d <= self.range) & (d > 1e-9) & (forward >= d * self.cos_half)
        return rows[seen] * self.grid.width + cols[seen], d[seen]


class SquareFootprint(_OffsetQuery):
    """Square footprint of side ``side`` [m] under the vehicle, aligned with its heading (Eq. 2)."""

    def __init__(self, grid: GridSpec, side: float):
        super().__init__(grid, side / math.sqrt(2.0))
        self.half = side / 2.0

    def cells(self, pose: np.ndarray) -> np.ndarray:
        """Flat indices of the cells whose centres lie in the footprint."""
        rows, cols, dx, dy = self._candidates(pose)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        lon = c * dx + s * dy  # R(theta)^T dp
        lat = -s * dx + c * dy
        # Half-open square, like pixel coverage: exactly (side / resolution)^2 cells when the
        # heading is grid-aligned, wherever the vehicle sits within its cell.
        h, eps = self.half, 1e-9
        seen = (lon >= -h - eps) & (lon < h - eps) & (lat >= -h - eps) & (lat < h - eps)
        return rows[seen] * self.grid.width + cols[seen]
