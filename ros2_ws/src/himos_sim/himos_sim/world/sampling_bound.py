"""How long sampling every target of a map takes at least: a planner-free lower bound.

The score of a mission is the share of targets whose cell centre has been under the DLC footprint
(Eq. 4; :class:`himos_core.sensors.fov.SquareFootprint`, a ``side`` x ``side`` square centred on
the vehicle and aligned with its heading).  The vehicle's planar speed is at most ``v_max``
(:func:`himos_core.vehicle.clip_control`).  :func:`sampling_time_lower_bound` turns the target
layout alone into a time below which **no** planner - not even one that knows every target and
flies the best possible path, crabbing sideways or diagonally - can have sampled all targets.

The argument (all lengths in m; ``r = side / sqrt(2)``, the half-diagonal of the footprint, so the
footprint lies in the disc ``D(p, r)`` around the vehicle position ``p`` whatever the heading):

Let ``gamma`` be the polyline through the vehicle positions at the sensor updates, of length
``L <= v_max * T``.  Every target ``t`` is sampled from some position ``p`` on ``gamma`` with
``|p - t| <= r``.  Pick any ``rho >= 0`` and put ``R = r + rho``.

* **Sweep term.**  Each disc ``D(t, rho)`` lies in ``D(p, R)``, so the union
  ``A_rho = U_t D(t, rho)`` is covered by the union of the discs ``D(p, R)``, ``p`` on ``gamma``.
  Moving the disc's centre by ``dl`` adds at most ``2 R dl`` of new area (the lune of two discs),
  and adds nothing inside ``A_rho`` while the centre is farther than ``R + rho`` from every target.
  So ``area(A_rho) <= pi R^2 + 2 R L_in``, where ``L_in`` is the length of ``gamma`` inside
  ``W = U_t D(t, r + 2 rho)``.
* **Transit term.**  ``gamma`` enters every connected component of ``W`` (it comes within ``r``
  of each target).  Ordering the components by first entry, the stretch between two first entries
  crosses the sand between components, each crossing at least as long as the gap it crosses, and
  the crossings form a connected graph over the components.  So the length of ``gamma`` outside
  ``W``, ``L_out``, is at least the minimum spanning tree of the components under the gap
  distance, which equals ``sum_e max(0, |e| - 2 (r + 2 rho))`` over the edges ``e`` of the
  Euclidean minimum spanning tree of the targets (the contraction of a monotone edge-weight
  transform).
* ``L = L_in + L_out``, hence ``T >= [max(0, area(A_rho) - pi R^2) / (2 R) + tree(rho)] / v_max``
  for every ``rho``; the bound is the maximum over a grid of ``rho`` values.

``area(A_rho)`` is counted on a sub-grid of ``resolution / 3`` whose cell centres include every
target centre, only sub-cells lying wholly inside some ``D(t, rho)`` (an under-count, so the bound
stays a bound).  The Euclidean MST comes from the Delaunay triangulation, which contains one.

What it guarantees: below ``t_s`` seconds no planner has sampled *all* targets, whatever it knows.
What it does not: it says nothing about 90 % or 95 % of the targets (a planner may get close to
100 % well before ``t_s``); it ignores the start pose, the turn-rate limit, the map border and the
discrete 2 Hz updates; and it is loose: against an omniscient lawnmower flown through the
simulator's footprint it comes to about a half (every cell a target) to a third (targets in 12 %
of the cells) of the plan's time (``test_sampling_bound.py``), because the footprint's diagonal
(``sqrt 2`` m) is its worst-case width and the disc argument gives away another ``rho`` on each
side.  Per m^2 of coral it is worth at most ~0.4 m of track at that density, so certifying 1000 s
(500 m) would take ~1250 m^2 of coral, half of a 50 m map.  :func:`sweep_time_estimate` is the
other number, not a bound: the time to sweep every coral region once with a heading-aligned 1 m
swath, which on those test blocks comes to 86 % of the heading-aligned lawnmower's time.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy import ndimage

from himos_core.world.grid import SeabedWorld

__all__ = ["SamplingBound", "sampling_time_lower_bound", "sweep_time_estimate", "euclidean_mst_lengths"]

#: Values of ``rho`` [m] the bound is maximised over.
RHO_GRID_M: tuple[float, ...] = tuple(round(0.05 * k, 2) for k in range(0, 41))


@dataclass(frozen=True)
class SamplingBound:
    """A lower bound on the time to sample every target, and its parts (see the module doc)."""

    t_s: float            #: the bound [s] = length_m / v_max
    length_m: float       #: lower bound on the path length [m]
    rho_m: float          #: the ``rho`` that gave the maximum
    sweep_m: float        #: sweep term at that ``rho`` [m]
    transit_m: float      #: transit (MST) term at that ``rho`` [m]

    def as_dict(self) -> dict:
        return asdict(self)


def euclidean_mst_lengths(points: np.ndarray) -> np.ndarray:
    """Edge lengths of a Euclidean minimum spanning tree of ``points`` (n x 2), n - 1 values."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import minimum_spanning_tree
    from scipy.spatial import Delaunay

    pts = np.asarray(points, dtype=float)
    n = len(pts)
    if n < 2:
        return np.zeros(0)
    if n == 2:
        return np.array([float(np.hypot(*(pts[1] - pts[0])))])
    try:
        simplices = Delaunay(pts).simplices
        edges = np.concatenate([simplices[:, [0, 1]], simplices[:, [1, 2]], simplices[:, [0, 2]]])
    except Exception:  # all points collinear: the MST is the chain along the line
        order = np.lexsort((pts[:, 1], pts[:, 0]))
        edges = np.stack([order[:-1], order[1:]], axis=1)
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    w = np.hypot(*(pts[edges[:, 0]] - pts[edges[:, 1]]).T)
    tree = minimum_spanning_tree(coo_matrix((w, (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr())
    out = tree.data
    if out.size != n - 1:  # cannot happen for distinct points; a silent forest would not be a bound
        raise ValueError(f"spanning tree has {out.size} edges for {n} points (duplicate points?)")
    return np.sort(out)


def _target_points(world: SeabedWorld) -> np.ndarray:
    rows, cols = np.nonzero(world.targets)
    xs, ys = world.grid.centre_of(rows, cols)
    return np.column_stack([xs, ys]).astype(float)


def sampling_time_lower_bound(world: SeabedWorld, v_max: float = 0.5, dlc_side: float = 1.0,
                              rhos: tuple[float, ...] = RHO_GRID_M) -> SamplingBound:
    """Lower bound on the time [s] any planner needs to sample every target of ``world``.

    ``v_max`` [m/s] is the vehicle's top planar speed and ``dlc_side`` [m] the DLC footprint's side
    (Tab. I: 0.5 m/s, 1 m).  See the module docstring for the argument and its limits.
    """
    if not (v_max > 0 and dlc_side > 0):
        raise ValueError("v_max and dlc_side must be positive")
    pts = _target_points(world)
    if len(pts) == 0:
        return SamplingBound(0.0, 0.0, 0.0, 0.0, 0.0)
    r = dlc_side / math.sqrt(2.0)
    mst = euclidean_mst_lengths(pts)

    # distance of every sub-cell centre to the nearest target centre (exact: targets are sub-cells)
    g = world.grid
    k = 3
    h = g.resolution / k
    rows, cols = np.nonzero(world.targets)
    sub = np.ones((g.height * k, g.width * k), dtype=bool)
    sub[rows * k + k // 2, cols * k + k // 2] = False
    dist = np.sort(ndimage.distance_transform_edt(sub, sampling=h).ravel())
    slack = h / math.sqrt(2.0)  # a sub-cell whose centre is within rho - slack lies inside D(t, rho)

    best = SamplingBound(0.0, 0.0, 0.0, 0.0, 0.0)
    for rho in rhos:
        big_r = r + rho
        inside = int(np.searchsorted(dist, rho - slack, side="right")) if rho > slack else 0
        area = inside * h * h
        sweep = max(0.0, area - math.pi * big_r * big_r) / (2.0 * big_r)
        transit = float(np.clip(mst - 2.0 * (r + 2.0 * rho), 0.0, None).sum())
        length = sweep + transit
        if length > best.length_m:
            best = SamplingBound(length / v_max, length, float(rho), sweep, transit)
    return best


def sweep_time_estimate(world: SeabedWorld, v_max: float = 0.5, swath: float = 1.0) -> dict:
    """Time [s] to sweep every coral region once with a ``swath``-wide footprint - NOT a bound.

    ``(coral area / swath + tree) / v_max``, ``tree`` being the minimum spanning tree of the coral
    regions (8-connected) under the gap distance minus one swath (cell centre to cell centre, the
    footprint reaching ``swath / 2`` to either side).  It is what a vehicle needs that flies
    heading-aligned lanes over all the coral and hops between regions along the shortest tree; it
    is neither a lower bound (an omniscient planner skips coral without targets and can crab
    diagonally with a ``sqrt 2`` swath) nor an upper one (lanes do not pack perfectly, a tour is
    longer than a tree).  Returns ``{"t_s", "coral_m2", "tree_m"}``.
    """
    g = world.grid
    coral_m2 = float(np.count_nonzero(world.coral_region)) * g.resolution ** 2
    rows, cols = np.nonzero(world.coral_region)
    tree = 0.0
    if rows.size >= 2:
        xs, ys = g.centre_of(rows, cols)
        mst = euclidean_mst_lengths(np.column_stack([xs, ys]))
        tree = float(np.clip(mst - swath, 0.0, None).sum())
    return {"t_s": (coral_m2 / swath + tree) / v_max, "coral_m2": coral_m2, "tree_m": tree}
