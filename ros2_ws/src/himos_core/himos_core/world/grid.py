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


def crop_world(world: SeabedWorld, area) -> SeabedWorld:
    """``world`` cut to the rectangle ``area`` = [x_min, y_min, x_max, y_max] (map frame, m),
    widened to whole cells and kept inside the map; its grid keeps the map frame (the origin
    moves to the area's corner).  ValueError (one line) for an area outside the map or too small."""
    import math

    vals = [float(v) for v in area]
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"area must be 4 finite numbers [x_min, y_min, x_max, y_max], got {list(area)!r}")
    x0, y0, x1, y1 = vals
    g = world.grid
    ex0, ex1, ey0, ey1 = g.extent
    if not (x0 < x1 and y0 < y1):
        raise ValueError(f"area [{x0:g}, {y0:g}, {x1:g}, {y1:g}] is empty: x_min < x_max and y_min < y_max are needed")
    res = g.resolution
    c0 = max(int(math.floor((x0 - g.origin_x) / res + 1e-9)), 0)
    c1 = min(int(math.ceil((x1 - g.origin_x) / res - 1e-9)), g.width)
    r0 = max(int(math.floor((y0 - g.origin_y) / res + 1e-9)), 0)
    r1 = min(int(math.ceil((y1 - g.origin_y) / res - 1e-9)), g.height)
    if c1 - c0 < 1 or r1 - r0 < 1:
        raise ValueError(f"area [{x0:g}, {y0:g}, {x1:g}, {y1:g}] lies outside the map "
                         f"[{ex0:g}, {ey0:g}, {ex1:g}, {ey1:g}]")
    sub = GridSpec(width=c1 - c0, height=r1 - r0, resolution=res,
                   origin_x=g.origin_x + c0 * res, origin_y=g.origin_y + r0 * res)
    cut = (slice(r0, r1), slice(c0, c1))
    return SeabedWorld(sub, world.substrate[cut], world.targets[cut], world.coral_region[cut],
                       name=f"{world.name}_area", meta={**world.meta, "area": [sub.extent[0], sub.extent[2],
                                                                            sub.extent[1], sub.extent[3]]})
