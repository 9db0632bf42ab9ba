"""Adaptive multi-resolution spatial graph (HIMoS Sec. IV-A, Alg. 1 lines 1-5).

The map is tiled by **macro regions** of ``macro_size`` (4 m, Tab. I) anchored at the grid
origin; each can be split into 2 x 2 **micro regions** of ``micro_size`` (2 m).  When the map
side is not a multiple of the region size, the last row / column of regions is partial (it
covers only the cells that exist), so the regions always tile the map exactly; a partial macro
region may have only one or two micro children.

Node ids are derived from grid position and never change:

* macro region (R, C)  -> id ``R * n_macro_cols + C``                     (0 .. n_macro - 1)
* micro region (r, c)  -> id ``n_macro + r * n_micro_cols + c``            (n_macro .. n_all - 1)

where micro (r, c) is a child of macro (r // 2, c // 2).  A node is represented by its region
centroid (of the cells it actually covers, so partial regions have their centre inside the map).

``IsBlockObserved`` (line 3) uses the **mean Bernoulli variance** of the substrate belief over
the macro region's cells, ``mean_j B^S_j (1 - B^S_j)``, and is true when it is strictly below
``split_threshold``.  Bernoulli variance is what Sec. IV-A aggregates as the node noise nu^2, so
the split test and the GP noise use the same measure; it is 0.25 at the prior B^S = 0.5.  The
default threshold 0.10 (= 0.4 x prior variance): one FLS look at range d leaves a cell with
variance 0.0475 at d = 3 m (P_TP = 0.95) and 0.09 at the 6 m range limit, so the region mean
falls below 0.10 once about three quarters of its cells have had one reliable look
(0.25 (1 - f) + 0.05 f < 0.10  <=>  f > 0.75) - the region is "observed" without needing
every cell seen, and a region the sonar only grazed stays one macro node.

Splits are permanent (``SplitMacroBlock`` is never undone): once a region has been resolved into
micro nodes, later evidence changes their statistics, not the topology, which keeps the node ids
and the visited set stable across calls.

Aggregation is vectorised: two label images (cell -> macro id, cell -> micro id) are built once,
and every per-call statistic is one ``np.bincount`` over the 40 000 cells of a 50 m map.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.spatial.distance import cdist

from himos_core.world.grid import GridSpec

__all__ = ["Node", "MultiResolutionGraph", "MACRO", "MICRO", "PairCache", "gather"]

MACRO = "macro"
MICRO = "micro"


@dataclass(frozen=True)
class Node:
    """One region of V_opt.  Cells covered: rows ``[row0, row1)`` x cols ``[col0, col1)``."""

    id: int
    level: str            # 'macro' | 'micro'
    centre: tuple[float, float]
    half_size: float      # half of the shorter side of the region actually covered [m]
    area: float           # [m^2], of the cells actually covered
    row0: int
    row1: int
    col0: int
    col1: int

    def cells(self, width: int) -> np.ndarray:
        """Flat indices (row * width + col) of the cells of the region."""
        rows = np.arange(self.row0, self.row1)
        cols = np.arange(self.col0, self.col1)
        return (rows[:, None] * width + cols[None, :]).ravel()


def _cells_per(size: float, resolution: float, name: str) -> int:
    n = size / resolution
    k = int(round(n))
    if k < 1 or abs(n - k) > 1e-6 * max(1.0, n):
        raise ValueError(f"{name}={size} m is not a whole number of {resolution} m cells")
    return k


class MultiResolutionGraph:
    """V_opt = V_macro U V_micro over a :class:`GridSpec`; stateful (splits persist).

    Per-node arrays (indexed by node id, length ``n_all``): ``centre`` (n_all x 2), ``half_size``,
    ``area``, ``is_macro``, ``bounds`` (row0, row1, col0, col1), ``parent`` (macro id of a micro
    node, -1 for macro nodes), and ``n_cells``.
    """

    def __init__(self, grid: GridSpec, macro_size: float, micro_size: float, split_threshold: float):
        if grid.width < 1 or grid.height < 1:
            raise ValueError(f"grid must have at least one cell, got {grid.width} x {grid.height}")
        self.grid = grid
        self.split_threshold = float(split_threshold)
        mc = _cells_per(macro_size, grid.resolution, "macro_size")
        uc = _cells_per(micro_size, grid.resolution, "micro_size")
        if mc != 2 * uc:
            raise ValueError(f"macro region ({mc} cells) must be twice a micro region ({uc} cells)")
        self.macro_cells, self.micro_cells = mc, uc
        H, W = grid.height, grid.width
        self.n_macro_rows, self.n_macro_cols = -(-H // mc), -(-W // mc)
        self.n_micro_rows, self.n_micro_cols = -(-H // uc), -(-W // uc)
        self.n_macro = self.n_macro_rows * self.n_macro_cols
        self.n_micro = self.n_micro_rows * self.n_micro_cols
        self.n_all = self.n_macro + self.n_micro

        rows, cols = np.divmod(np.arange(grid.size), W)
        #: cell -> macro id and cell -> micro id (flat, row-major like the belief)
        self.macro_label = (rows // mc) * self.n_macro_cols + cols // mc
        self.micro_label = self.n_macro + (rows // uc) * self.n_micro_cols + cols // uc

        # geometry of every potential node, macro ids first
        mr, mcol = np.divmod(np.arange(self.n_macro), self.n_macro_cols)
        ur, ucol = np.divmod(np.arange(self.n_micro), self.n_micro_cols)
        row0 = np.concatenate([mr * mc, ur * uc])
        col0 = np.concatenate([mcol * mc, ucol * uc])
        side = np.concatenate([np.full(self.n_macro, mc), np.full(self.n_micro, uc)])
        row1 = np.minimum(row0 + side, H)
        col1 = np.minimum(col0 + side, W)
        self.bounds = np.stack([row0, row1, col0, col1], axis=1).astype(np.int64)
        res = grid.resolution
        cx = grid.origin_x + 0.5 * (col0 + col1) * res
        cy = grid.origin_y + 0.5 * (row0 + row1) * res
        self.centre = np.stack([cx, cy], axis=1)
        self.n_cells = ((row1 - row0) * (col1 - col0)).astype(np.int64)
        self.area = self.n_cells * res * res
        self.half_size = 0.5 * np.minimum(row1 - row0, col1 - col0) * res
        self.is_macro = np.arange(self.n_all) < self.n_macro
        self.parent = np.full(self.n_all, -1, dtype=np.int64)
        self.parent[self.n_macro:] = (ur // 2) * self.n_macro_cols + ucol // 2
        # children of macro m: micro ids whose parent is m (1, 2 or 4 of them)
        order = np.argsort(self.parent[self.n_macro:], kind="stable")
        self._child_ids = self.n_macro + order
        counts = np.bincount(self.parent[self.n_macro:], minlength=self.n_macro)
        self._child_start = np.concatenate([[0], np.cumsum(counts)])

        #: split[m] is True once macro m has been replaced by its micro children (permanent)
        self.split = np.zeros(self.n_macro, dtype=bool)
        self._dist = PairCache(self.centre, _pairwise, self.CACHE_LIMIT)

    # -- topology --------------------------------------------------------------------------
    def children(self, macro_id: int) -> np.ndarray:
        """Micro ids of macro region ``macro_id`` (SplitMacroBlock's output)."""
        m = int(macro_id)
        return self._child_ids[self._child_start[m]:self._child_start[m + 1]]

    @property
    def active(self) -> np.ndarray:
        """Boolean mask over node ids of V_opt: unsplit macro nodes and children of split ones."""
        mask = np.empty(self.n_all, dtype=bool)
        mask[:self.n_macro] = ~self.split
        mask[self.n_macro:] = self.split[self.parent[self.n_macro:]]
        return mask

    def active_ids(self) -> np.ndarray:
        """Ids of V_opt = V_macro U V_micro, ascending (macro nodes first)."""
        return np.flatnonzero(self.active)

    def micro_ids(self) -> np.ndarray:
        """Ids of V_micro."""
        return self.n_macro + np.flatnonzero(self.split[self.parent[self.n_macro:]])

    def level(self, node_id: int) -> str:
        return MACRO if node_id < self.n_macro else MICRO

    def node(self, node_id: int) -> Node:
        i = int(node_id)
        if not 0 <= i < self.n_all:
            raise ValueError(f"node id {i} is outside 0..{self.n_all - 1}")
        r0, r1, c0, c1 = (int(v) for v in self.bounds[i])
        return Node(i, self.level(i), (float(self.centre[i, 0]), float(self.centre[i, 1])),
                    float(self.half_size[i]), float(self.area[i]), r0, r1, c0, c1)

    def nodes(self) -> list[Node]:
        """V_opt as :class:`Node` records (for display and tests; the planner uses the arrays)."""
        return [self.node(i) for i in self.active_ids()]

    def node_at(self, point: np.ndarray, level: str) -> int:
        """Id of the region of ``level`` containing ``point`` (clamped into the map)."""
        g = self.grid
        r, c = g.cell_of(point[0], point[1])
        r = int(np.clip(r, 0, g.height - 1))
        c = int(np.clip(c, 0, g.width - 1))
        labels = self.macro_label if level == MACRO else self.micro_label
        return int(labels[r * g.width + c])

    #: potential-node count up to which the all-pairs matrices are cached (2000^2 doubles = 32 MB);
    #: a 50 m map has 794 potential nodes, an 88 m map 1936
    CACHE_LIMIT = 2000

    def distances(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Euclidean distances between node centroids ``a`` x ``b`` (ids), from the all-pairs
        matrix when the graph is small enough (:class:`PairCache`, ``CACHE_LIMIT``)."""
        return self._dist(a, b)

    # -- Alg. 1 lines 2-5 ------------------------------------------------------------------
    def macro_uncertainty(self, variance: np.ndarray) -> np.ndarray:
        """Mean Bernoulli variance of B^S over every macro region's cells (length n_macro)."""
        sums = np.bincount(self.macro_label, weights=variance, minlength=self.n_macro)
        return sums / self.n_cells[:self.n_macro]

    def is_block_observed(self, variance: np.ndarray) -> np.ndarray:
        """IsBlockObserved for every macro region: mean variance strictly below the threshold."""
        return self.macro_uncertainty(variance) < self.split_threshold

    def update(self, variance: np.ndarray) -> np.ndarray:
        """Split every unsplit macro region that IsBlockObserved; return the newly split ids.

        ``variance`` is the flat per-cell Bernoulli variance B^S (1 - B^S).  Regions already
        split stay split whatever the variance (splits are permanent).
        """
        variance = np.asarray(variance, dtype=np.float64).ravel()
        if variance.shape[0] != self.grid.size:
            raise ValueError(f"belief has {variance.shape[0]} cells, grid has {self.grid.size}")
        new = self.is_block_observed(variance) & ~self.split
        self.split |= new
        return np.flatnonzero(new)

    def force_split(self, macro_ids) -> None:
        """Split the given macro regions regardless of the belief (benchmarks, tests)."""
        self.split[np.asarray(macro_ids, dtype=np.int64)] = True

    def region_labels(self) -> np.ndarray:
        """cell -> id of the active region containing it (flat, like the belief)."""
        return np.where(self.split[self.macro_label], self.micro_label, self.macro_label)

    def coverage_count(self) -> np.ndarray:
        """How many active regions' boxes contain each cell (flat); all ones when they tile.

        Computed from the node boxes (``bounds``), independently of the label images, so tests
        can check both.  A loop over the (at most a few thousand) nodes, not over cells.
        """
        box = np.zeros(self.grid.shape, dtype=np.int64)
        for i in self.active_ids():
            r0, r1, c0, c1 = self.bounds[i]
            box[r0:r1, c0:c1] += 1
        return box.ravel()

    # ------------------------------------------------------------------------------------
    def __repr__(self) -> str:
        return (f"MultiResolutionGraph({self.grid.width}x{self.grid.height} cells, "
                f"{self.n_macro_rows}x{self.n_macro_cols} macro, {int(self.split.sum())} split)")


def _pairwise(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return cdist(a, b)


@nb.njit(cache=True, error_model="numpy")
def gather(mat, rows, cols, symmetric):
    """mat[rows][:, cols] in one pass (:class:`PairCache`, the all-pairs caches of the graph and the
    planner's GP kernel), with the
    layout numpy gives that expression: Fortran order (the column index is advanced last).  The
    layout matters: LAPACK takes another path on a C-ordered Gram matrix, with other bits.
    ``symmetric``: mat equals its transpose bit for bit (the caller checked), so column j of the
    result is read along row cols[j] of mat, in memory order."""
    out = np.empty((cols.size, rows.size))
    if symmetric:
        for j in range(cols.size):
            src = mat[cols[j]]
            for i in range(rows.size):
                out[j, i] = src[rows[i]]
        return out.T
    for i in range(rows.size):
        src = mat[rows[i]]
        for j in range(cols.size):
            out[j, i] = src[cols[j]]
    return out.T


class PairCache:
    """``f(points[a], points[b])`` for id arrays ``a`` x ``b``: the all-pairs matrix of ``f`` is
    computed on first use when there are at most ``limit`` points, and served by one compiled
    gather (:func:`gather`, the layout and the bits of ``matrix[a][:, b]``); above the limit
    ``f`` is evaluated directly and returned in the same (Fortran) layout, so that LAPACK takes the
    same path on a Gram matrix whichever side of the limit a map falls.  Serves the node-centroid
    distances (graph) and the GP kernel (planner).

    ``symmetric``: the matrix equals its transpose bit for bit (checked once, not assumed), so a
    gather may read rows in memory order."""

    def __init__(self, points: np.ndarray, f, limit: int):
        self.points, self.f, self.limit = points, f, int(limit)
        self.matrix: np.ndarray | None = None
        self.symmetric = False

    def __call__(self, a, b) -> np.ndarray:
        a = np.asarray(a, dtype=np.int64)
        b = np.asarray(b, dtype=np.int64)
        if self.points.shape[0] > self.limit:
            return np.asfortranarray(self.f(self.points[a], self.points[b]))
        if self.matrix is None:
            self.matrix = self.f(self.points, self.points)
            self.symmetric = bool(np.array_equal(self.matrix, self.matrix.T))
        return gather(self.matrix, a, b, self.symmetric)
