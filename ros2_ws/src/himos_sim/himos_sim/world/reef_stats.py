"""Statistics of a reef map's layout: fragmentation, islands, sand gaps, far-from-habitat share.

These are the measures the benchmark classes are defined and checked by; the generator
(:mod:`himos_sim.world.reef_generator`) uses the same definitions when it enforces them, and the
suite (:mod:`himos_sim.world.suite`) reports them.  All take a boolean hard-substrate mask
``[row, col]`` and the cell size ``resolution`` [m]; distances are between cell centres.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

__all__ = [
    "FAR_M", "ISLAND_CLOSING_M", "ISLAND_MIN_AREA_M2", "fragmentation", "far_share", "island_labels",
    "island_count", "min_island_gap",
]

#: "Far from habitat": farther than this from any hard-substrate cell [m] (1.5 x the FLS range).
FAR_M = 9.0
#: Islands are the connected components of hard substrate after a morphological closing with a
#: disc of this radius [m]: sand channels and holes narrower than ~2 x this do not split an island.
ISLAND_CLOSING_M = 1.0
#: Components (after the closing) smaller than this [m^2] of hard substrate are not islands.
ISLAND_MIN_AREA_M2 = 1.0

_EIGHT = np.ones((3, 3), dtype=bool)


def fragmentation(substrate: np.ndarray, resolution: float = 0.25) -> float:
    """Fragmentation of the hard substrate: hard/sand edge length per hard area [m^-1].

    ``E / A`` where ``E`` is the total length [m] of cell edges that separate a hard cell from a
    sand cell (4-neighbour edges, so boundaries are measured as on the raster) and ``A`` is the
    hard-substrate area [m^2].  This is the class-level *edge density* of landscape ecology
    (FRAGSTATS' ED, normalised by class area instead of landscape area), i.e. the
    perimeter-to-area ratio of the hard substrate taken as a whole.

    Why this measure: it rises both with the number of patches (n equal round patches of total
    area A give E/A proportional to sqrt(n/A)) and with the raggedness of their outlines, which
    are the two things that make a map hard to search (more sand/hard transitions to find, more
    short hops between fragments); it is continuous (two patches touching by one cell do not
    change it by a jump, unlike a patch count); and it does not depend on the map size.  The map
    border is not counted, so cropping a window out of a map does not fragment it.  Reference
    values: one round patch of radius r scores about 8r / (pi r^2) = 2.5 / r (the raster boundary
    has Manhattan length); a single isolated cell scores 4 / resolution = 16 m^-1.
    Returns 0.0 for a map without hard substrate.
    """
    s = np.asarray(substrate, dtype=bool)
    hard_cells = int(np.count_nonzero(s))
    if hard_cells == 0:
        return 0.0
    edges = np.count_nonzero(s[:, 1:] != s[:, :-1]) + np.count_nonzero(s[1:, :] != s[:-1, :])
    return float(edges * resolution / (hard_cells * resolution * resolution))


def far_share(substrate: np.ndarray, resolution: float = 0.25, far_m: float = FAR_M) -> float:
    """Share of the map's cells farther than ``far_m`` from every hard-substrate cell.

    Distance is Euclidean between cell centres, within the map (nothing is assumed beyond the
    border).  A map without hard substrate scores 1.0.  With the FLS range of 6 m, a vehicle in
    such a cell sees no habitat and would have to travel > 3 m before it could.
    """
    s = np.asarray(substrate, dtype=bool)
    if not s.any():
        return 1.0
    dist = ndimage.distance_transform_edt(~s, sampling=resolution)
    return float(np.count_nonzero(dist > far_m) / s.size)


def _disc(radius_cells: int) -> np.ndarray:
    yy, xx = np.mgrid[-radius_cells:radius_cells + 1, -radius_cells:radius_cells + 1]
    return xx * xx + yy * yy <= radius_cells * radius_cells


def island_labels(substrate: np.ndarray, resolution: float = 0.25, closing_m: float = ISLAND_CLOSING_M,
                  min_area_m2: float = ISLAND_MIN_AREA_M2) -> tuple[np.ndarray, int]:
    """Label the islands of the hard substrate: ``(labels, n)``, labels 1..n on hard cells, else 0.

    An island is an 8-connected component of the hard substrate closed with a disc of radius
    ``closing_m`` (the closing only decides which hard cells belong together; it adds no cells),
    holding at least ``min_area_m2`` of hard substrate.  Hard cells of smaller components get 0.
    Islands are numbered by decreasing area (ties by first cell in row-major order).
    """
    s = np.asarray(substrate, dtype=bool)
    k = max(int(round(closing_m / resolution)), 0)
    if k > 0:
        pad = k + 1  # pad with sand, so the closing does not glue islands to the border
        closed = ndimage.binary_closing(np.pad(s, pad), structure=_disc(k))[pad:-pad, pad:-pad] | s
    else:
        closed = s
    lab, n = ndimage.label(closed, structure=_EIGHT)
    lab = np.where(s, lab, 0)
    area = np.bincount(lab.ravel(), minlength=n + 1).astype(float) * resolution * resolution
    area[0] = 0.0
    first = np.full(n + 1, lab.size, dtype=np.int64)
    flat = lab.ravel()
    nz = np.flatnonzero(flat)
    np.minimum.at(first, flat[nz], nz)
    kept = [i for i in range(1, n + 1) if area[i] >= min_area_m2 and area[i] > 0]
    kept.sort(key=lambda i: (-area[i], first[i]))
    remap = np.zeros(n + 1, dtype=np.int32)
    for new, old in enumerate(kept, start=1):
        remap[old] = new
    return remap[lab], len(kept)


def island_count(substrate: np.ndarray, resolution: float = 0.25) -> int:
    """Number of islands (:func:`island_labels`)."""
    return island_labels(substrate, resolution)[1]


def min_island_gap(substrate: np.ndarray, resolution: float = 0.25) -> float:
    """Narrowest sand gap between two distinct islands [m]; ``inf`` with fewer than two islands.

    The gap between two cells is their centre distance minus one cell (the sand strictly between
    their edges along the line joining them), so two islands whose nearest cells are 7 m apart
    centre to centre are separated by 6.75 m of sand.  Hard cells outside every island (specks
    below the minimum area) are ignored; :func:`himos_sim.world.reef_generator.generate_paper_reef`
    leaves none.
    """
    lab, n = island_labels(substrate, resolution)
    if n < 2:
        return math.inf
    best = math.inf
    for i in range(1, n):  # distance of island i to every island numbered after it
        dist = ndimage.distance_transform_edt(lab != i, sampling=resolution)
        later = lab > i
        if later.any():
            best = min(best, float(dist[later].min()))
    return best - resolution
