"""The batch mission runner, the Boustrophedon baseline and the `himos run` CLI."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.results import MissionResult
from himos_core.world.grid import GridSpec, SeabedWorld
from himos_core.world.map_io import save_map
from himos_planning.baselines.boustrophedon import Boustrophedon, lane_waypoints
from himos_sim.cli import main as himos
from himos_sim.runner.mission import run_mission

PARAMS = load_params()


def _world(size_m: float = 20.0, seed: int = 0) -> SeabedWorld:
    n = int(size_m / 0.25)
    g = GridSpec(n, n, 0.25)
    rng = np.random.default_rng(seed)
    s = rng.random(g.shape) < 0.4
    return SeabedWorld(g, s, s & (rng.random(g.shape) < 0.1), name="rand")


def test_lanes_tile_the_map_at_the_footprint_width():
    pts = lane_waypoints((0.0, 20.0, 0.0, 20.0), 1.0, np.array([3.0, 3.0, 0.0]))
    ys = np.unique(pts[:, 1])
    assert np.allclose(np.diff(ys), 1.0) and ys[0] == 0.5 and ys[-1] == 19.5
    assert pts[0].tolist() == [3.0, 2.5]          # joins the nearest lane at the start's x
    assert pts[1].tolist() == [19.5, 2.5]         # runs to its far end
    assert pts[2, 1] == 3.5                       # then the side with more lanes (north)


def test_boustrophedon_mission_is_feasible_deterministic_and_covers():
    world = _world()
    start = np.array([3.0, 3.0, 0.0])
    a = run_mission(world, Boustrophedon(), start, 300.0, 7, PARAMS)
    b = run_mission(world, Boustrophedon(), start, 300.0, 7, PARAMS)
    assert a.timeline == b.timeline and a.trajectory == b.trajectory
    assert len(a.timeline) == 601 and a.timeline[-1][0] == 300.0
    assert a.clipped_commands == 0 and a.boundary_hits == 0
    traj = np.array(a.trajectory)
    step = np.hypot(np.diff(traj[:, 1]), np.diff(traj[:, 2]))
    assert step.max() <= PARAMS.vehicle.v_max * PARAMS.vehicle.dt + 1e-9
    dyaw = np.abs((np.diff(traj[:, 3]) + math.pi) % (2 * math.pi) - math.pi)
    assert dyaw.max() <= PARAMS.vehicle.omega_max * PARAMS.vehicle.dt + 1e-9
    # 300 s at 0.5 m/s with 1 m lanes covers ~150 m^2 of 400 m^2, minus lane changes.
    assert 0.25 < a.ratio < 0.45
    samples = [s for _, s in a.timeline]
    assert samples == sorted(samples) and a.sampled == samples[-1]


def test_result_json_holds_the_contract_fields(tmp_path):
    world = _world(10.0)
    path = save_map(world, tmp_path / "w.yaml")
    out = tmp_path / "res" / "result.json"
    rc = himos(["run", "--planner", "boustrophedon", "--map", str(path), "--start", "2,2,0",
                "--budget", "60", "--seed", "1", "--out", str(out), "--quiet"])
    assert rc == 0
    doc = json.loads(out.read_text())
    for key in ["planner", "map", "seed", "budget_s", "total_targets", "sampled", "ratio", "timeline",
                "trajectory", "local_solve_s", "global_solve_s"]:
        assert key in doc
    assert doc["planner"] == "boustrophedon" and doc["budget_s"] == 60.0 and doc["seed"] == 1
    assert doc["ratio"] == pytest.approx(doc["sampled"] / doc["total_targets"])
    assert len(doc["trajectory"][0]) == 4 and doc["trajectory"][0][1:3] == [2.0, 2.0]
    assert MissionResult.from_json(out).sampled == doc["sampled"]


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--map", "/nonexistent/m.yaml"], "cannot read map file"),
        (["--map", "no_such_suite_map"], "not a suite map name"),
        (["--start", "99,2,0"], "outside the map"),
        (["--budget", "-5"], "budget must be a positive"),
    ],
)
def test_run_cli_bad_input_one_line(tmp_path, capsys, args, fragment):
    path = save_map(_world(10.0), tmp_path / "w.yaml")
    base = {"--map": str(path), "--start": "2,2,0", "--budget": "10"}
    for k, v in zip(args[::2], args[1::2]):
        base[k] = v
    argv = ["run", "--planner", "boustrophedon", "--out", str(tmp_path / "r.json"), "--quiet"]
    for k, v in base.items():
        argv += [k, v]
    assert himos(argv) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and len(err.splitlines()) == 1


def test_run_cli_rejects_malformed_start(capsys):
    with pytest.raises(SystemExit) as exc:
        himos(["run", "--planner", "boustrophedon", "--map", "x.yaml", "--start", "1,nan"])
    assert exc.value.code == 2
    assert "start must be X,Y,YAW" in capsys.readouterr().err


@pytest.mark.slow
def test_result_json_carries_directive_and_horizon_records(tmp_path):
    """Issue 15: every directive (issue time, v_next, level, T_local, outcome) and every local
    solve's horizon H and iteration count are in result.json."""
    from himos_core.params import load_params
    from himos_core.results import MissionResult
    from himos_core.world.catalogue import suite_map_path, suite_start_poses
    from himos_core.world.map_io import load_map
    from himos_planning.hierarchy import HimosPlanner
    from himos_sim.runner.mission import run_mission

    params = load_params()
    world = load_map(suite_map_path("easy_01"))
    planner = HimosPlanner()
    res = run_mission(world, planner, np.array(suite_start_poses("easy_01")[0]), 40.0, 0, params)
    res.to_json(tmp_path / "result.json")
    back = MissionResult.from_json(tmp_path / "result.json")
    assert back.directives and len(back.directives) == len(planner.directives)
    for rec, (t, d) in zip(back.directives, planner.directives):
        assert rec["t"] == pytest.approx(t) and rec["v_next"] == pytest.approx(list(d.v_next), abs=1e-6)
        assert rec["level"] == d.v_next_level and rec["t_local"] == pytest.approx(d.t_local, abs=1e-6)
        assert rec["outcome"] in ("reached", "timeout", "retry", "open")
        assert (rec["t_end"] is None) == (rec["outcome"] == "open")
    assert all(r["outcome"] != "open" for r in back.directives[:-1])      # only the last may be open
    lp = params.local_planner
    assert len(back.local_solves) == len(planner.plans) == len(back.local_solve_s)
    for (t, h, it, st, status), (tp, plan) in zip(back.local_solves, planner.plans):
        assert t == pytest.approx(tp) and h == plan.horizon and it == plan.iterations
        assert lp.h_min <= h <= lp.h_max and it >= 0 and isinstance(status, str)
