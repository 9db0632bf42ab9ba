"""`experiments.coverage`: each target's distance to a run's recorded path, and the report section.

The geometry is checked on hand-made paths with known answers; the bound (a target that was ever
under the DLC counts as within DLC reach of the thinned, rounded path the run file keeps) on a real
mission of a turning planner, against the footprints of its full-rate trajectory.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.sensors.fov import SquareFootprint
from himos_core.world.catalogue import suite_map_path
from himos_core.world.map_io import load_map
from himos_planning.planners import make_planner
from himos_sim.experiments import coverage as COV
from himos_sim.experiments.records import _thin
from himos_sim.runner.mission import run_mission

PARAMS = load_params()
V = PARAMS.vehicle.v_max
SIDE = PARAMS.sensors.dlc.side
E = COV._POSE_ERROR


def test_a_straight_leg_at_full_speed_has_no_slack():
    # (0, 0) -> (5, 0) in 10 s at v_max = 0.5 m/s, a pose every 2.5 s: the chords are the path.
    traj = [[2.5 * i, 1.25 * i, 0.0, 0.0] for i in range(5)]
    a, b, slack = COV.path_slack(traj, V)
    assert len(a) == 4 and slack.max() < 0.04            # only the 1 mm rounding allowance
    tg = np.array([[2.0, 0.5], [7.0, 0.0], [2.5, -3.0], [0.0, 0.0]])
    d = COV.path_distances(traj, tg, V)
    want = np.array([0.5, 2.0, 3.0, 0.0])
    assert np.all(d <= want) and np.all(d >= want - slack.max() - E - 1e-12)


def test_a_hovering_leg_has_the_whole_flight_as_slack():
    # Two poses at the same place 2.5 s apart: the vehicle may have been anywhere within
    # v_max * 2.5 / 2 = 0.625 m of it (flown out and back).
    traj = [[0.0, 0.0, 0.0, 0.0], [2.5, 0.0, 0.0, 1.0]]
    _, _, slack = COV.path_slack(traj, V)
    assert slack[0] == pytest.approx(0.625)
    d = COV.path_distances(traj, np.array([[1.0, 0.0], [0.0, 0.5]]), V)
    assert d[0] == pytest.approx(1.0 - 0.625 - E) and d[1] == 0.0
    with pytest.raises(ValueError, match="empty trajectory"):
        COV.path_distances([], np.zeros((1, 2)), V)


def test_the_pruned_distances_equal_the_full_ones_below_r_max():
    rng = np.random.default_rng(3)
    steps = rng.uniform(-1.0, 1.0, (200, 2)) * 0.6
    xy = np.cumsum(steps, axis=0) + 25.0
    traj = np.column_stack([2.5 * np.arange(200), xy, np.zeros(200)])
    tg = rng.uniform(0.0, 50.0, (3000, 2))
    full = COV.path_distances(traj, tg, V)
    pruned = COV.path_distances(traj, tg, V, r_max=6.0)
    near = full <= 6.0
    assert near.sum() > 100 and (~near).sum() > 100
    assert np.array_equal(pruned[near], full[near]) and np.all(np.isinf(pruned[~near]))


@pytest.mark.slow
def test_every_target_the_dlc_saw_counts_as_within_dlc_reach_of_the_recorded_path():
    world = load_map(suite_map_path("medium_01"))
    res = run_mission(world, make_planner("mcts_cheap"), np.array([3.0, 3.0, math.pi / 4]), 200.0, 5, PARAMS)
    fp = SquareFootprint(world.grid, PARAMS.sensors.dlc.side)
    seen = np.zeros(world.grid.size, bool)
    for _, x, y, yaw in res.trajectory:                   # every 0.5 s step, as the DLC sampled
        seen[fp.cells(np.array([x, y, yaw]))] = True
    under = seen.reshape(world.grid.shape) & np.asarray(world.targets)
    assert under.sum() >= res.sampled > 20
    # what a run file keeps: a pose every 2.5 s, positions to 1 mm (records.execute_run)
    kept = [[t, round(x, 3), round(y, 3), round(yaw, 4)] for t, x, y, yaw in _thin(res.trajectory, 2.5)]
    yaw_change = np.abs(np.diff(np.unwrap(np.asarray(res.trajectory)[:, 3]))).sum()
    assert yaw_change > 10.0                             # the path turns: the chords cut corners
    tg = COV.target_xy(world)
    radius = COV.sensor_radii(PARAMS)["DLC reach"]
    d = COV.path_distances(kept, tg, V, r_max=radius)
    r, c = np.nonzero(np.asarray(world.targets))
    assert np.all(d[under[r, c]] <= radius)
    cov = COV.run_coverage({"trajectory": kept, "ratio": res.ratio}, world, COV.sensor_radii(PARAMS), V, SIDE)
    assert 0.0 < cov["conversion"] <= 1.0
    assert cov["DLC reach"] <= cov["FLC range"] <= cov["FLS range"]


def test_the_table_counts_runs_without_a_trajectory_or_map_and_skips_other_planners():
    world = load_map(suite_map_path("easy_01"))
    traj = [[2.5 * i, 3.0 + 1.25 * i, 3.0, 0.0] for i in range(20)]
    runs = [{"planner": "himos", "trajectory": traj, "ratio": 0.01, "map": "easy_01"},
            {"planner": "himos", "trajectory": [], "ratio": 0.0, "map": "easy_01"},
            {"planner": "himos", "trajectory": traj, "ratio": 0.0, "map": "lost"},
            {"planner": "other", "trajectory": traj, "ratio": 0.5, "map": "easy_01"}]
    radii = COV.sensor_radii(PARAMS)
    covered, missing = COV.coverage_runs(runs, lambda r: world if r["map"] == "easy_01" else None, radii, V, ["himos"],
                                         SIDE)
    assert missing == 2 and [r["ratio"] for r, _ in covered] == [0.01]
    header, rows = COV.coverage_table(covered, radii, ["himos"], str.upper)
    assert len(rows) == 1 and rows[0][:2] == ["HIMOS", "1"]
    assert len(header) == len(rows[0]) == 3 + len(radii) + 2


def test_where_the_targets_went_sums_to_one_in_rings():
    values = [{"sampled": 0.5, "DLC reach": 0.6, "FLC range": 0.8, "FLS range": 0.9},
              {"sampled": 0.7, "DLC reach": 0.8, "FLC range": 0.8, "FLS range": 1.0}]
    parts = COV.where_targets_went(values, ["DLC reach", "FLC range", "FLS range"])
    assert [name for name, _ in parts] == ["sampled", "within DLC reach, not sampled",
                                           "within FLC range, not within DLC reach",
                                           "within FLS range, not within FLC range", "never within FLS range"]
    assert [share for _, share in parts] == pytest.approx([0.6, 0.1, 0.1, 0.15, 0.05])
    assert sum(share for _, share in parts) == pytest.approx(1.0)


def test_re_swept_is_zero_for_a_straight_leg_a_half_there_and_back_and_high_when_circling():
    line = [[2.5 * i, 5.0 + 1.25 * i, 5.0, 0.0] for i in range(17)]                      # 20 m east
    back = line + [[40.0 + 2.5 * i, 25.0 - 1.25 * i, 5.0, math.pi] for i in range(1, 17)]  # and back
    # a 1 m-radius circle, a lap every 12.6 s, for 200 s
    t = np.arange(0.0, 200.1, 2.5)
    loop = np.column_stack([t, 10.0 + np.cos(0.5 * t), 10.0 + np.sin(0.5 * t), 0.5 * t + math.pi / 2])
    r_line, r_back, r_loop = (COV.reswept_share(p, SIDE, 0.25) for p in (line, back, loop))
    assert abs(r_line) < 0.03 and abs(r_back - 0.5) < 0.03 and r_loop > 0.8
    # lanes one footprint apart (a lawnmower) overlap nothing
    xs = [5.0 + 1.25 * i for i in range(9)]
    xy = [(x, 5.0 + 1.0 * k) for k in range(6) for x in (xs if k % 2 == 0 else xs[::-1])]
    lanes = [[2.5 * i, x, y, 0.0] for i, (x, y) in enumerate(xy)]
    assert abs(COV.reswept_share(lanes, SIDE, 0.25)) < 0.05
