"""Sensor models and FOV geometry against Tab. I; determinism of the simulated observations."""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.sensors import SectorFov, SquareFootprint, flc_model, fls_model
from himos_core.world.grid import GridSpec, SeabedWorld
from himos_sim.simulator import Simulator

PARAMS = load_params()
GRID = GridSpec(width=80, height=80, resolution=0.25)  # 20 m x 20 m


def _world(substrate: bool, targets: bool) -> SeabedWorld:
    s = np.full(GRID.shape, substrate)
    return SeabedWorld(GRID, s, np.full(GRID.shape, targets) & s)


@pytest.mark.parametrize("model, state", [(fls_model, "substrate"), (flc_model, "targets")])
def test_empirical_rates_match_table_one(model, state):
    sensor = model(PARAMS)
    rng = np.random.default_rng(1)
    n_updates = 400
    edges = np.linspace(0.0, sensor.range, 6)
    for truth in (True, False):
        world = _world(substrate=True, targets=truth) if state == "targets" else _world(truth, False)
        sim = Simulator(world, np.array([10.0, 10.0, 0.3]), PARAMS, seed=int(rng.integers(1 << 30)))
        obs = [getattr(sim.sense(), sensor.name) for _ in range(n_updates)]
        d = np.concatenate([o.distances for o in obs]).astype(float)
        z = np.concatenate([o.outcomes for o in obs]).astype(float)
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = (d > lo) & (d <= hi)
            assert sel.sum() > 200, (lo, hi, sel.sum())
            expected = np.mean(sensor.p_tp(d[sel]) if truth else sensor.p_fp(d[sel]))
            se = math.sqrt(max(expected * (1 - expected), 1e-4) / sel.sum())
            assert abs(z[sel].mean() - expected) < 5 * se + 1e-3, (truth, lo, hi, z[sel].mean(), expected)


def test_profiles_are_the_table_one_lines():
    fls, flc = fls_model(PARAMS), flc_model(PARAMS)
    assert fls.p_tp(3.0) == pytest.approx(0.95) and fls.p_fp(3.0) == pytest.approx(0.05)
    assert flc.p_tp(2.5) == pytest.approx(0.85) and flc.p_fp(2.5) == pytest.approx(0.15)
    assert fls.half_fov == pytest.approx(math.radians(45)) and flc.half_fov == pytest.approx(math.radians(30))


def _visible(fov: SectorFov, pose) -> set[int]:
    cells, _ = fov.cells(np.asarray(pose, dtype=float))
    return set(cells.tolist())


def _flat(x: float, y: float) -> int:
    r, c = GRID.cell_of(x, y)
    return int(r * GRID.width + c)


def test_sector_fov_inside_and_outside():
    fls = fls_model(PARAMS)
    fov = SectorFov(GRID, fls.range, fls.half_fov)
    pose = (10.0, 10.0, 0.0)  # cell corner, heading east
    seen = _visible(fov, pose)
    assert _flat(10.0 + 5.6, 10.1) in seen            # ahead, within range
    assert _flat(10.0 + 6.4, 10.1) not in seen         # ahead, beyond R = 6 m
    assert _flat(10.0 - 1.0, 10.1) not in seen         # behind
    r = 3.0
    assert _flat(10 + r * math.cos(math.radians(40)), 10 + r * math.sin(math.radians(40))) in seen
    assert _flat(10 + r * math.cos(math.radians(50)), 10 + r * math.sin(math.radians(50))) not in seen
    # Every visible centre obeys the definition, and the sector's area matches pi R^2 / 4.
    cells, d = fov.cells(np.asarray(pose))
    rows, cols = np.divmod(cells, GRID.width)
    cx, cy = GRID.centre_of(rows, cols)
    assert np.allclose(d, np.hypot(cx - 10, cy - 10))
    assert np.all(d <= 6.0) and np.all(np.abs(np.arctan2(cy - 10, cx - 10)) <= math.radians(45) + 1e-12)
    assert len(cells) * 0.25**2 == pytest.approx(math.pi * 36 / 4, rel=0.03)


def test_sector_rotates_with_heading():
    flc = flc_model(PARAMS)
    fov = SectorFov(GRID, flc.range, flc.half_fov)
    east = _visible(fov, (10.0, 10.0, 0.0))
    north = _visible(fov, (10.0, 10.0, math.pi / 2))
    # Rotating every east-sector cell centre by +90 deg about the pose gives the north sector.
    rows, cols = np.divmod(np.array(sorted(east)), GRID.width)
    cx, cy = GRID.centre_of(rows, cols)
    rotated = {_flat(10.0 - (y - 10.0), 10.0 + (x - 10.0)) for x, y in zip(cx, cy)}
    assert rotated == north
    assert _flat(10.1, 11.5) in north and _flat(11.5, 10.1) not in north


def test_dlc_footprint_square_and_heading():
    fp = SquareFootprint(GRID, PARAMS.sensors.dlc.side)
    for pose in [(10.0, 10.0, 0.0), (10.1, 9.93, 0.0), (10.125, 10.125, math.pi / 2)]:
        cells = fp.cells(np.asarray(pose))
        assert len(cells) == 16
        rows, cols = np.divmod(cells, GRID.width)
        cx, cy = GRID.centre_of(rows, cols)
        assert np.all(np.abs(cx - pose[0]) <= 0.5) and np.all(np.abs(cy - pose[1]) <= 0.5)
    diag = fp.cells(np.array([10.0, 10.0, math.pi / 4]))
    rows, cols = np.divmod(diag, GRID.width)
    cx, cy = GRID.centre_of(rows, cols)
    lon = (cx - 10) * math.cos(math.pi / 4) + (cy - 10) * math.sin(math.pi / 4)
    lat = -(cx - 10) * math.sin(math.pi / 4) + (cy - 10) * math.cos(math.pi / 4)
    assert np.all(np.abs(lon) <= 0.5) and np.all(np.abs(lat) <= 0.5)
    assert _flat(10.0 + 0.6, 10.0) not in set(diag.tolist())  # corner of the axis-aligned square
    assert abs(len(diag) - 16) <= 4


def test_same_seed_same_observations_bit_for_bit():
    rng = np.random.default_rng(5)
    s = rng.random(GRID.shape) < 0.4
    world = SeabedWorld(GRID, s, s & (rng.random(GRID.shape) < 0.3))
    commands = rng.uniform([-0.3, -0.3, -1.0], [0.5, 0.3, 1.0], size=(40, 3))

    def run(seed):
        sim = Simulator(world, np.array([10.0, 10.0, 0.0]), PARAMS, seed)
        out = []
        for u in commands:
            up = sim.sense()
            out.append((up.fls.cells.tobytes(), up.fls.outcomes.tobytes(), up.fls.distances.tobytes(),
                        up.flc.outcomes.tobytes(), up.dlc.cells.tobytes(), sim.pose.tobytes()))
            sim.step(u)
        return out

    assert run(3) == run(3)
    assert run(3) != run(4)


def test_scoring_never_double_counts():
    s = np.ones(GRID.shape, dtype=bool)
    t = np.zeros(GRID.shape, dtype=bool)
    t[40, 40] = t[40, 41] = t[44, 40] = True  # two under the start footprint, one 1 m north
    sim = Simulator(SeabedWorld(GRID, s, t), np.array([10.1, 10.1, 0.0]), PARAMS, 0)
    assert sim.sense().dlc.newly_sampled == 2
    for _ in range(5):  # hover
        assert sim.sense().dlc.newly_sampled == 0
        sim.step(np.zeros(3))
    assert sim.sampled == 2
    for _ in range(4):  # 1 m north, sideways (sway)
        sim.step(np.array([0.0, 0.5, 0.0]))
    up = sim.sense()
    assert up.dlc.newly_sampled == 1 and up.dlc.sampled_total == 3
    for _ in range(4):
        sim.step(np.array([0.0, -0.5, 0.0]))
    assert sim.sense().dlc.newly_sampled == 0 and sim.sampled == 3
