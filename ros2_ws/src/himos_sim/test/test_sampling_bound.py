"""The planner-free lower bound on the time to sample every target, and the sweep estimate.

The bound is checked against its known value on simple layouts, and against feasible plans: an
omniscient vehicle flown along a lawnmower (heading-aligned and crabbing diagonally, which is the
fastest way to sweep dense targets with a square footprint) through the simulator's own DLC
footprint must never beat it.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial.distance import pdist, squareform

from himos_core.sensors.fov import SquareFootprint
from himos_core.world.grid import GridSpec, SeabedWorld
from himos_sim.world.sampling_bound import euclidean_mst_lengths, sampling_time_lower_bound, sweep_time_estimate

V, DT = 0.5, 0.5  # Tab. I: 0.5 m/s, 2 Hz


def _world(targets: np.ndarray, coral: np.ndarray | None = None) -> SeabedWorld:
    grid = GridSpec(width=targets.shape[1], height=targets.shape[0], resolution=0.25)
    coral = targets if coral is None else coral
    return SeabedWorld(grid=grid, substrate=coral | targets, targets=targets, coral_region=coral)


def _fly(world: SeabedWorld, waypoints: list[tuple[float, float]], yaw_offset: float = 0.0) -> tuple[float, int]:
    """Fly ``waypoints`` at V (one pose per DT), heading = track direction + ``yaw_offset``.

    Returns (mission time [s], targets sampled), sampling with the simulator's DLC footprint.
    """
    fp = SquareFootprint(world.grid, 1.0)
    step = V * DT
    poses = []
    for (x0, y0), (x1, y1) in zip(waypoints[:-1], waypoints[1:]):
        seg = math.hypot(x1 - x0, y1 - y0)
        yaw = math.atan2(y1 - y0, x1 - x0) + yaw_offset
        k = max(int(math.ceil(seg / step)), 1)
        for i in range(k):
            f = i / k
            poses.append((x0 + f * (x1 - x0), y0 + f * (y1 - y0), yaw))
    poses.append((waypoints[-1][0], waypoints[-1][1], poses[-1][2]))
    seen = np.zeros(world.grid.size, dtype=bool)
    for p in poses:
        seen[fp.cells(np.array(p))] = True
    return (len(poses) - 1) * DT, int(np.count_nonzero(seen & world.targets.ravel()))


def _lawnmower(x0: float, x1: float, y0: float, y1: float, spacing: float) -> list[tuple[float, float]]:
    pts, y, left = [], y0, True
    while y <= y1 + 1e-9:
        pts += [(x0, y), (x1, y)] if left else [(x1, y), (x0, y)]
        left = not left
        y += spacing
    return pts


def test_mst_from_delaunay_equals_the_dense_mst():
    rng = np.random.default_rng(3)
    lattice = np.array([(x, y) for x in np.arange(0.125, 4.0, 0.25) for y in np.arange(0.125, 3.0, 0.25)])
    for pts in (rng.uniform(0, 20, (300, 2)), lattice, lattice[rng.random(len(lattice)) < 0.3]):
        dense = np.sort(minimum_spanning_tree(squareform(pdist(pts))).data)
        assert np.allclose(euclidean_mst_lengths(pts), dense)
    line = np.array([(0.125 + 0.25 * k, 1.125) for k in range(10)])  # collinear: Delaunay has no triangles
    assert np.allclose(euclidean_mst_lengths(line), 0.25)


def test_two_far_targets_need_the_gap_minus_two_footprint_reaches():
    t = np.zeros((80, 80), dtype=bool)
    t[40, 4] = t[40, 64] = True  # 15 m apart
    b = sampling_time_lower_bound(_world(t))
    r = math.sqrt(2) / 2
    assert b.transit_m == pytest.approx(15.0 - 2 * r) and b.sweep_m == 0.0 and b.rho_m == 0.0
    assert b.t_s == pytest.approx((15.0 - 2 * r) / V)
    assert sampling_time_lower_bound(_world(np.zeros((8, 8), dtype=bool))).t_s == 0.0
    one = np.zeros((80, 80), dtype=bool)  # one target can be sampled at once
    one[40, 4] = True
    assert sampling_time_lower_bound(_world(one)).t_s == 0.0


@pytest.mark.parametrize("density", [1.0, 0.12])
def test_bound_never_beats_a_feasible_omniscient_plan(density):
    rng = np.random.default_rng(0)
    t = np.zeros((80, 120), dtype=bool)  # 30 m x 20 m
    block = rng.random((32, 32)) < density  # 8 m x 8 m blocks
    t[8:40, 8:40] = block
    t[40:72, 80:112] = block  # a second block, 10 m east and 8 m north of the first's far corner
    coral = np.zeros_like(t)
    coral[8:40, 8:40] = coral[40:72, 80:112] = True  # the blocks are the coral regions
    world = _world(t, coral)
    bound = sampling_time_lower_bound(world)
    plans = {
        # heading-aligned lanes 1 m apart (footprint 1 m wide), block by block
        "aligned": (_lawnmower(2.0, 10.0, 2.5, 10.0, 1.0) + _lawnmower(20.0, 28.0, 10.5, 18.0, 1.0), 0.0),
        # crabbing with the footprint's diagonal across the track (a swath of up to sqrt 2 m), lanes
        # 1.25 m apart and 0.5 m longer at each end, where the diamond's corners are narrow
        "crab": (_lawnmower(1.5, 10.5, 2.1, 10.0, 1.25) + _lawnmower(19.5, 28.5, 10.1, 18.0, 1.25), math.pi / 4),
    }
    for name, (waypoints, yaw_offset) in plans.items():
        time_s, sampled = _fly(world, waypoints, yaw_offset)
        assert sampled == world.total_targets, name  # the plan is feasible: it samples everything
        assert bound.t_s <= time_s, (name, bound, time_s)
    crab_time = _fly(world, *plans["crab"])[0]
    assert crab_time < _fly(world, *plans["aligned"])[0]  # crabbing is the faster plan...
    assert bound.t_s >= 0.3 * crab_time  # ...and the bound is not vacuous (measured: 0.51 dense, 0.34 at p = 0.12)
    assert bound.sweep_m > 0 and bound.transit_m > 0  # both terms count here
    # the sweep estimate (not a bound) is close to, and a little under, the heading-aligned plan
    sweep = sweep_time_estimate(world)["t_s"]
    assert 0.8 * _fly(world, *plans["aligned"])[0] <= sweep <= _fly(world, *plans["aligned"])[0]


def test_sweep_estimate_is_coral_area_over_swath_plus_the_gaps():
    coral = np.zeros((80, 200), dtype=bool)
    coral[8:24, 8:24] = True  # 4 m x 4 m
    coral[8:24, 104:120] = True  # another, 20 m gap between the edges (centre to centre 24.25 m)
    t = coral & (np.random.default_rng(1).random(coral.shape) < 0.2)
    e = sweep_time_estimate(_world(t, coral))
    assert e["coral_m2"] == 32.0
    # gap between the nearest cell centres is 24.25 - 4.0 = 20.25 m, minus one 1 m swath
    assert e["tree_m"] == pytest.approx(20.25 - 1.0)
    assert e["t_s"] == pytest.approx((32.0 + 19.25) / V)
