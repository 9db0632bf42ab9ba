"""Grid geometry and the ground-truth seabed (HIMoS Sec. II).

Arrays are indexed ``[row, col]`` with row 0 at the map origin (the south edge) and columns
growing east, so that ``row * width + col`` is the cell index of nav_msgs/OccupancyGrid.  (Map
*images* have row 0 at the north edge, as in map_server; :mod:`himos_core.world.map_io` flips.)
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class GridSpec:
    """Geometry of a ``height x width`` grid of square cells; origin = lower-left corner [m]."""

    width: int
    height: int
    resolution: float
    origin_x: float = 0.0
    origin_y: float = 0.0

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    @property
    def size(self) -> int:
        return self.width * self.height

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the map [m]."""
        return (
            self.origin_x,
            self.origin_x + self.width * self.resolution,
            self.origin_y,
            self.origin_y + self.height * self.resolution,
        )

    def cell_of(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) of the cells containing points (x, y); may lie outside the grid."""
        col = np.floor((np.asarray(x) - self.origin_x) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y) - self.origin_y) / self.resolution).astype(np.int64)
        return row, col

    def centre_of(self, row: np.ndarray | int, col: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """Map-frame (x, y) of cell centres [m]."""
        x = self.origin_x + (np.asarray(col) + 0.5) * self.resolution
        y = self.origin_y + (np.asarray(row) + 0.5) * self.resolution
        return x, y

    def contains(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        return (row >= 0) & (row < self.height) & (col >= 0) & (col < self.width)


@dataclass
class SeabedWorld:
    """Ground truth: substrate ``s`` (True = hard) and coral targets ``c`` per cell.

    ``coral_region`` marks the cells labelled coral in the map (habitat-level regions, always hard
    substrate); ``targets`` are the discrete targets instantiated inside them.  Corals only live
    on hard substrate: ``targets`` implies ``substrate`` (checked on construction).
    """

    grid: GridSpec
    substrate: np.ndarray
    targets: np.ndarray
    coral_region: np.ndarray = None  # type: ignore[assignment]
    name: str = "map"
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        shape = self.grid.shape
        self.substrate = np.ascontiguousarray(self.substrate, dtype=bool)
        self.targets = np.ascontiguousarray(self.targets, dtype=bool)
        if self.coral_region is None:
            self.coral_region = self.targets.copy()
        self.coral_region = np.ascontiguousarray(self.coral_region, dtype=bool)
        for name in ("substrate", "targets", "coral_region"):
            if getattr(self, name).shape != shape:
                raise ValueError(f"{name} has shape {getattr(self, name).shape}, grid is {shape}")
        if np.any(self.targets & ~self.substrate):
            raise ValueError("a coral target lies on sand: corals live only on hard substrate")

    @property
    def total_targets(self) -> int:
        return int(self.targets.sum())
