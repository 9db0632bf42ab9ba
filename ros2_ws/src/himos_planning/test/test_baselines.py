"""The MCTS and With Prior baselines (HIMoS Sec. VI)."""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from himos_core.params import ParamError, load_params, params_from_dict
from himos_core.planner_api import MissionContext
from himos_core.sensors import SquareFootprint, flc_model, fls_model
from himos_core.vehicle import step
from himos_core.world.grid import GridSpec, SeabedWorld
from himos_planning.baselines.mcts import ACTIONS, MctsPlanner
from himos_planning.baselines.with_prior import cache as route_cache
from himos_planning.baselines.with_prior.cache import route_cache_dir, route_key
from himos_planning.baselines.with_prior.follower import RouteFollower
from himos_planning.baselines.with_prior.ortools_op import solve_prior_op, solve_prior_op_info
from himos_planning.baselines.with_prior.planner import WithPriorPlanner
from himos_planning.baselines.with_prior.route import PriorRoute, plan_prior_route, prior_graph
from himos_planning.belief import Belief
from himos_planning.global_planner import solve_op_brute_force
from himos_planning.global_planner.op.problem import path_length
from himos_planning.planners import PLANNERS, make_planner
from himos_sim.runner.mission import run_mission

PARAMS = load_params()


def _belief(grid: GridSpec) -> Belief:
    return Belief(grid, PARAMS.belief, fls_model(PARAMS), flc_model(PARAMS))


def _mcts(grid: GridSpec, sims: int, start=(10.0, 10.0, 0.0), seed: int = 0, batch: int | None = None) -> MctsPlanner:
    planner = MctsPlanner(sims=sims, batch=batch)
    planner.reset(MissionContext(grid, PARAMS, np.asarray(start), 100.0, seed))
    return planner


# -- MCTS ---------------------------------------------------------------------------------------
def test_action_space_is_table_one_and_inside_the_limits():
    v, w = PARAMS.vehicle.v_max, PARAMS.vehicle.omega_max
    vd = v / math.sqrt(2.0)
    expected = {(v, 0, 0), (0, v, 0), (0, -v, 0), (vd, vd, 0), (vd, -vd, 0),
                (v, 0, w / 2), (v, 0, -w / 2), (v, 0, w), (v, 0, -w)}
    assert {tuple(np.round(a, 12)) for a in ACTIONS} == {tuple(np.round(a, 12)) for a in expected}
    assert np.all(np.hypot(ACTIONS[:, 0], ACTIONS[:, 1]) <= v + 1e-12)
    assert np.all(np.abs(ACTIONS[:, 2]) <= w + 1e-12)


@pytest.mark.parametrize("batch", [1, 20])
def test_mcts_sways_over_a_confident_target_beside_the_footprint(batch):
    """A known target 0.25-0.5 m to the left of the footprint edge: sway left covers it, whether
    the simulations run one by one or in batches."""
    grid = GridSpec(80, 80, 0.25)
    belief = _belief(grid)
    # Everything around is known sand (no reward, no information), except one coral cell.
    belief.l_s[:] = PARAMS.belief.l_min
    belief.l_c[:] = PARAMS.belief.l_min
    pose = np.array([10.0, 10.0, 0.0])
    # footprint covers y in [9.5, 10.5); the cell centred at y = 10.625 (row 42) is 0.125-0.375 m
    # beyond its edge, and sway left (+0.25 m) brings it inside.
    r, c = 42, 40
    cell = r * grid.width + c
    belief.l_s[cell] = PARAMS.belief.l_max
    belief.l_c[cell] = PARAMS.belief.l_max
    assert belief.target_prob()[cell] > 0.9
    dlc = SquareFootprint(grid, PARAMS.sensors.dlc.side)
    assert cell not in dlc.cells(pose)
    planner = _mcts(grid, sims=60, start=pose, batch=batch)
    u = planner.control(0.0, pose, belief)
    assert planner.sims_done == [60]
    assert cell in dlc.cells(step(pose, u, PARAMS.vehicle.dt))
    # Sway left, the left diagonal and one turn cover the cell (nothing else is worth anything), so
    # any of them is right; the other six actions miss it.
    covering = [a for a in ACTIONS if cell in dlc.cells(step(pose, a, PARAMS.vehicle.dt))]
    assert len(covering) == 3 and any(np.allclose(u, a) for a in covering)


def test_mcts_is_deterministic_for_a_seed_and_sim_count_and_stays_in_the_limits():
    rng = np.random.default_rng(3)
    grid = GridSpec(60, 60, 0.25)
    s = rng.random(grid.shape) < 0.4
    world = SeabedWorld(grid, s, s & (rng.random(grid.shape) < 0.1), name="rand")
    runs = []
    for _ in range(2):
        planner = MctsPlanner(sims=12)
        res = run_mission(world, planner, np.array([2.0, 2.0, 0.3]), 15.0, 5, PARAMS)
        runs.append((res, planner))
    (a, pa), (b, pb) = runs
    assert a.trajectory == b.trajectory and a.timeline == b.timeline
    assert a.clipped_commands == 0 and a.boundary_hits == 0
    assert len(pa.timings.local_solve_s) == 30 and pa.timings.global_solve_s == []
    assert pa.sims_done == [12] * 30
    traj = np.array(a.trajectory)
    stepd = np.hypot(np.diff(traj[:, 1]), np.diff(traj[:, 2]))
    assert stepd.max() <= PARAMS.vehicle.v_max * PARAMS.vehicle.dt + 1e-9
    dyaw = np.abs((np.diff(traj[:, 3]) + math.pi) % (2 * math.pi) - math.pi)
    assert dyaw.max() <= PARAMS.vehicle.omega_max * PARAMS.vehicle.dt + 1e-9


def test_mcts_excludes_actions_that_leave_the_map():
    grid = GridSpec(40, 40, 0.25)
    belief = _belief(grid)
    pose = np.array([9.9, 5.0, 0.0])        # 0.1 m from the east edge, facing it
    planner = _mcts(grid, sims=30, start=pose)
    u = planner.control(0.0, pose, belief)
    nxt = step(pose, u, PARAMS.vehicle.dt)
    assert nxt[0] < 10.0


def test_mcts_wall_clock_mode_and_registry():
    grid = GridSpec(40, 40, 0.25)
    params = dataclasses.replace(PARAMS, mcts=dataclasses.replace(PARAMS.mcts, sims=0, time_budget_s=0.05))
    planner = MctsPlanner()
    planner.reset(MissionContext(grid, params, np.array([5.0, 5.0, 0.0]), 10.0, 0))
    planner.control(0.0, np.array([5.0, 5.0, 0.0]), _belief(grid))
    assert planner.sims_done[0] >= 1 and planner.timings.local_solve_s[0] < 0.5
    for name in ("mcts", "mcts_cheap", "mcts_deep", "with_prior"):
        assert name in PLANNERS and make_planner(name).name == name
    cheap, default, deep = make_planner("mcts_cheap"), make_planner("mcts"), make_planner("mcts_deep")
    for p in (cheap, default, deep):
        p.reset(MissionContext(grid, PARAMS, np.array([5.0, 5.0, 0.0]), 10.0, 0))
    assert cheap.sims == PARAMS.mcts.sims_cheap < default.sims == PARAMS.mcts.sims < deep.sims == PARAMS.mcts.sims_deep
    with pytest.raises(ValueError, match="MCTS setting must be one of"):
        MctsPlanner("fast")


def test_mcts_and_with_prior_param_blocks_are_validated():
    assert PARAMS.mcts.sims > PARAMS.mcts.sims_cheap > 0 and PARAMS.with_prior.time_limit_s > 0
    for block, key, bad in (("mcts", "discount", 1.5), ("mcts", "depth", 0), ("mcts", "c_uct", -1.0),
                            ("mcts", "rollout_forward", 2.0), ("mcts", "batch", 0), ("mcts", "sims_deep", 0),
                            ("with_prior", "time_limit_s", 0.0), ("with_prior", "safety_limit_s", -5.0),
                            ("with_prior", "ortools_solution_limit", -1),
                            ("with_prior", "ortools_solution_limit", 2.5)):
        with pytest.raises(ParamError, match=f"{block}.{key}") as err:
            params_from_dict({block: {key: bad}})
        assert "\n" not in str(err.value)


def test_with_prior_runs_on_counted_work_by_default():
    # the parameter file's route is counted work, with a safety net far above the paper's 100 s
    wp = PARAMS.with_prior
    assert wp.ortools_solution_limit >= 1 and wp.time_limit_s == 100.0 and wp.safety_limit_s >= 5 * wp.time_limit_s
    assert params_from_dict({"with_prior": {"ortools_solution_limit": 0}}).with_prior.ortools_solution_limit == 0
    with pytest.raises(ParamError, match=r"^with_prior\.ortools_solution_limit must be an integer >= 0, got -3$"):
        params_from_dict({"with_prior": {"ortools_solution_limit": -3}})


# -- With Prior -----------------------------------------------------------------------------------
@pytest.fixture(autouse=True)
def _route_cache(tmp_path, monkeypatch):
    """Every test gets an empty route cache of its own (never the user's ~/.cache)."""
    monkeypatch.setenv("HIMOS_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache" / "with_prior"


def _counted(limit: int = 300, safety: float = 60.0, **with_prior):
    """Counted work at test size: a small solution limit and ILS, a safety net that never binds."""
    small = {"ortools_solution_limit": limit, "safety_limit_s": safety, "ils_max_iterations": 200, "ils_patience": 50}
    return dataclasses.replace(PARAMS, with_prior=dataclasses.replace(PARAMS.with_prior, **{**small, **with_prior}))


def _reef(size_m: float = 20.0, seed: int = 1) -> SeabedWorld:
    """Blocky substrate (2 m patches) with sparse targets on it."""
    n = int(size_m / 0.25)
    grid = GridSpec(n, n, 0.25)
    rng = np.random.default_rng(seed)
    blocks = rng.random((n // 8, n // 8)) < 0.35
    s = np.kron(blocks, np.ones((8, 8), dtype=bool))
    return SeabedWorld(grid, s, s & (rng.random(grid.shape) < 0.05), name="reef")


@pytest.mark.slow
def test_ortools_route_matches_brute_force_on_small_instances():
    # A solution limit, not wall time, ends the search: the same route under any load.  Trial 1
    # first reaches the optimum after 2031 solutions (OR-Tools 9.14); the 60 s time limit is only
    # a safety net (each solve takes ~1 s here).
    rng = np.random.default_rng(0)
    for trial in range(6):
        n = int(rng.integers(4, 9))
        pts = rng.uniform(0.0, 10.0, size=(n, 2))
        rewards = rng.uniform(0.1, 1.0, size=n)
        start = np.array([5.0, 5.0])
        budget = float(rng.uniform(6.0, 18.0))
        sd = np.hypot(*(pts - start).T)
        keep = sd <= budget
        route, ok = solve_prior_op(start, pts[keep], rewards[keep], budget, time_limit_s=60.0,
                                   solution_limit=4000)
        exact = solve_op_brute_force(start, pts, rewards, budget)
        got = float(rewards[keep][route].sum())
        assert ok and got == pytest.approx(exact.reward, abs=1e-9), trial
        assert path_length(start, pts[keep], route) <= budget + 1e-9


def test_prior_route_respects_the_budget_and_uses_the_true_density():
    world = _reef()
    graph = prior_graph(world.grid, PARAMS)
    route = plan_prior_route(graph, world, PARAMS, np.array([3.0, 3.0, 0.0]), 300.0, time_limit_s=1.0)
    assert route.d_rem == pytest.approx(300.0 / PARAMS.with_prior.route_c)     # D = T_total / route_c (issue 35)
    assert route.length <= route.d_rem + 1e-6
    assert path_length(np.array([3.0, 3.0]), graph.centre[route.ids], np.arange(len(route.ids))) <= route.d_rem + 1e-6
    # every routed region holds hard substrate; with blocky 2 m patches the reward is 1 per region
    assert route.ids.size > 0 and route.reward == pytest.approx(route.ids.size)
    assert route.reward >= route.ils_reward - 1e-9 or route.solver == "ils"


@pytest.mark.slow
def test_with_prior_leaves_route_nodes_in_route_order_at_the_tuned_weight():
    # At the parameter file's (tuned) terminal weight many directives end by timeout (35 % on the
    # tuning maps, docs/planners.md departures); the follower must still leave the route in its order.
    world = _reef(20.0, seed=2)
    params = dataclasses.replace(PARAMS, with_prior=dataclasses.replace(PARAMS.with_prior, time_limit_s=1.0))
    planner = WithPriorPlanner()
    run_mission(world, planner, np.array([3.0, 3.0, 0.0]), 90.0, 0, params)
    follower = planner.follower
    assert follower.marked == planner.prior.ids[:len(follower.marked)].tolist() and len(follower.marked) >= 3


@pytest.mark.slow
def test_with_prior_mission_visits_the_route_in_order():
    # How many route nodes are entered rather than timed out depends on the terminal weight; this
    # test checks the follower and HasReached with the pull that makes arrival the priority
    # (w_terminal = 10, 7 % timeouts on the tuning maps), not the tuned trade-off (w = 1).
    world = _reef(20.0, seed=2)
    params = dataclasses.replace(PARAMS, with_prior=dataclasses.replace(PARAMS.with_prior, time_limit_s=1.0),
                                 local_planner=dataclasses.replace(PARAMS.local_planner, w_terminal=10.0))
    planner = WithPriorPlanner()
    assert planner.needs_ground_truth
    res = run_mission(world, planner, np.array([3.0, 3.0, 0.0]), 90.0, 0, params)
    route = planner.prior
    assert len(res.global_solve_s) == 1 and res.global_solve_s[0] == pytest.approx(route.solve_s)
    follower = planner.follower
    assert isinstance(follower, RouteFollower)
    # the nodes left so far are exactly a prefix of the route, in order, and most were reached
    assert follower.marked == route.ids[:len(follower.marked)].tolist() and len(follower.marked) >= 3
    reached = [node for _, node, ok in planner.reached if ok]
    assert len(reached) >= 0.75 * len(planner.reached)
    # the trajectory enters the region (square of the reach radius) of each reached node, in route order
    traj = np.array(res.trajectory)[:, 1:3]
    first = []
    for node in reached:
        d = np.max(np.abs(traj - follower.graph.centre[node]), axis=1)
        hit = np.flatnonzero(d <= follower.reach_radius(float(follower.graph.half_size[node])) + 1e-6)
        assert hit.size
        first.append(hit[hit >= (first[-1] if first else 0)][0])
    assert first == sorted(first)
    assert res.clipped_commands == 0


# -- With Prior: counted work and the route cache -------------------------------------------------
_START = np.array([3.0, 3.0, 0.0])


def _solve(world, params, budget=300.0, start=_START, **kw):
    return plan_prior_route(prior_graph(world.grid, params), world, params, start, budget, **kw)


@pytest.mark.slow
def test_counted_route_repeats_exactly():
    world = _reef(24.0, seed=3)
    a, b = (_solve(world, _counted()) for _ in range(2))
    assert a.mode == "counted" and not a.clock_bound and not a.cached
    assert 1 <= a.ortools_solutions <= 300 and a.ids.size > 5
    assert a.ids.tolist() == b.ids.tolist() and a.reward == b.reward and a.length == b.length
    assert a.ortools_solutions == b.ortools_solutions and a.ils_work == b.ils_work
    assert a.length <= a.d_rem + 1e-6 and a.reward >= a.ils_reward


@pytest.mark.slow
def test_transit_matrix_gives_the_callback_search():
    rng = np.random.default_rng(5)
    pts = rng.uniform(0.0, 20.0, size=(60, 2))
    rewards = rng.uniform(0.1, 1.0, size=60)
    start = np.array([10.0, 10.0])
    runs = [[] for _ in range(2)]
    res = [solve_prior_op_info(start, pts, rewards, 45.0, 60.0, solution_limit=150, trace=tr, matrix=m)
           for tr, m in zip(runs, (True, False))]
    assert res[0].route.tolist() == res[1].route.tolist() and res[0].solutions == res[1].solutions == 150
    untraced = solve_prior_op_info(start, pts, rewards, 45.0, 60.0, solution_limit=150)
    assert untraced.route.tolist() == res[0].route.tolist()                     # tracing only observes
    assert [t[0] for t in runs[0]] == [t[0] for t in runs[1]] and [t[2] for t in runs[0]] == [t[2] for t in runs[1]]
    assert len(runs[0]) >= 2 and not res[0].clock_bound        # the search improved, and counted solutions ended it
    # the last improvement numbered <= N is the route of limit N (what the benchmark reads off a trace)
    k = runs[0][1][0]
    short = solve_prior_op_info(start, pts, rewards, 45.0, 60.0, solution_limit=k)
    assert float(rewards[short.route].sum()) == pytest.approx(runs[0][1][3], abs=1e-9)


@pytest.mark.slow
def test_route_cache_round_trip(_route_cache, capsys):
    world = _reef(24.0, seed=3)
    params = _counted()
    fresh = _solve(world, params)
    first = _solve(world, params, cache=True)
    files = list(_route_cache.glob("*.json"))
    assert route_cache_dir() == _route_cache and [f.stem for f in files] == [first.cache_key]
    assert not first.cached and first.ids.tolist() == fresh.ids.tolist()
    hit = _solve(world, params, cache=True)
    assert hit.cached and hit.ids.tolist() == fresh.ids.tolist()
    assert hit.reward == fresh.reward and hit.length == fresh.length and np.array_equal(hit.points, fresh.points)
    assert hit.first_solve_s == first.solve_s and hit.solve_s < first.solve_s
    assert capsys.readouterr().err == ""
    # the planner reads it too: its offline compute is then the cache look-up
    planner = WithPriorPlanner()
    planner.make_global(MissionContext(world.grid, params, _START, 300.0, 0, truth=world))
    assert planner.prior.cached and planner.prior.ids.tolist() == fresh.ids.tolist()


def test_route_key_names_what_the_route_depends_on(monkeypatch, tmp_path):
    world = _reef(24.0, seed=3)
    params = _counted()
    graph = prior_graph(world.grid, params)
    base = route_key(graph, world, params, _START, 300.0)
    assert route_key(graph, world, params, _START + [0.0, 0.0, 1.0], 300.0) == base       # yaw is not used
    assert route_key(graph, world, _counted(safety=30.0), _START, 300.0) == base             # the safety net
    assert route_key(graph, world, _counted(time_limit_s=20.0, ils_share=0.3), _START, 300.0) == base
    assert route_key(graph, world, _counted(resolve_ahead_s=60.0), _START, 300.0) == base    # when, not what
    other = _reef(24.0, seed=4)
    changed = [route_key(graph, world, params, _START + [0.5, 0.0, 0.0], 300.0),
               route_key(graph, world, params, _START, 301.0),
               route_key(graph, other, params, _START, 300.0),
               route_key(graph, world, _counted(limit=301), _START, 300.0),
               route_key(graph, world, _counted(ils_patience=51), _START, 300.0),
               route_key(graph, world, _counted(route_c=3.0), _START, 300.0),
               route_key(graph, world, params, _START, 300.0, exclude=(5,)),
               route_key(graph, world, dataclasses.replace(params, global_planner=dataclasses.replace(
                   params.global_planner, beta=0.7)), _START, 300.0)]
    assert len(set(changed + [base])) == 9
    assert route_key(graph, world, params, _START, 300.0, exclude=(7, 5)) == route_key(
        graph, world, params, _START, 300.0, exclude=(5, 7))                                # a set, not a list
    # the code that computes the route keys it too: the route solve and the whole global planner
    # package; how the route is cached, followed and flown does not change it, so it is not keyed
    names = {name for name, _ in route_cache.route_sources()}
    assert {"with_prior/route.py", "with_prior/ortools_op.py", "global_planner/op/ils.py",
            "global_planner/op/construction.py", "global_planner/op/moves.py", "global_planner/op/compiled/moves.py",
            "global_planner/op/compiled/construction.py", "global_planner/op/compiled/sums.py",
            "global_planner/graph.py", "global_planner/reward.py", "global_planner/node_stats.py"} <= names
    assert not {"with_prior/cache.py", "with_prior/follower.py", "with_prior/planner.py"} & names
    assert all(f.is_file() for _, f in route_cache.route_sources())
    # ... so an edit to one of them changes the key: key the route by a copy, then edit the copy
    copy = tmp_path / "reward.py"
    reward = "global_planner/reward.py"
    copy.write_text(dict(route_cache.route_sources())[reward].read_text())
    sources = [(name, copy if name == reward else f) for name, f in route_cache.route_sources()]
    monkeypatch.setattr(route_cache, "route_sources", lambda: sources)
    route_cache._code_sha256.cache_clear()
    try:
        same = route_key(graph, world, params, _START, 300.0)
        copy.write_text(copy.read_text() + "\n# an edit\n")
        route_cache._code_sha256.cache_clear()
        edited = route_key(graph, world, params, _START, 300.0)
    finally:
        monkeypatch.undo()
        route_cache._code_sha256.cache_clear()
    assert same == base and edited != base


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["garbage", "truncated", "other_ids", "wrong_key"])
def test_corrupt_cache_entry_warns_once_and_solves_again(_route_cache, capsys, damage):
    world = _reef(24.0, seed=3)
    params = _counted()
    first = _solve(world, params, cache=True)
    path = _route_cache / f"{first.cache_key}.json"
    text = path.read_text()
    if damage == "garbage":
        path.write_bytes(b"\x00\xff not json")
    elif damage == "truncated":
        path.write_text(text[:len(text) // 2])
    else:
        doc = json.loads(text)
        if damage == "other_ids":       # a well-formed entry, checksum and all, for a different route
            doc["route"]["ids"] = doc["route"]["ids"][1:]
            doc["route_sha256"] = route_cache.digest(doc["route"])
        else:
            doc["key"] = "0" * 64
        path.write_text(json.dumps(doc))
    capsys.readouterr()
    again = _solve(world, params, cache=True)
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("with_prior: warning: route cache ") and "solving the route again" in err[0]
    assert not again.cached and again.ids.tolist() == first.ids.tolist() and again.reward == first.reward
    hit = _solve(world, params, cache=True)                  # rewritten: a clean hit, no warning
    assert hit.cached and hit.ids.tolist() == first.ids.tolist() and capsys.readouterr().err == ""


def test_a_bound_safety_net_is_reported_and_not_cached(_route_cache, capsys):
    world = _reef(24.0, seed=3)
    route = _solve(world, _counted(limit=10 ** 9, safety=0.3), cache=True)
    err = capsys.readouterr().err.splitlines()
    # what the net did: it let the solve run its 0.3 s, then ended the search, with a route in hand
    assert route.clock_bound and route.mode == "counted"
    assert route.ils_s + route.ortools_s >= 0.95 * 0.3 and route.ortools_solutions >= 1
    assert route.ids.size > 0 and route.length <= route.d_rem + 1e-6
    assert len(err) == 1 and "safety net bound the counted solve" in err[0]
    assert not _route_cache.exists() or not list(_route_cache.glob("*.json"))
    # wall-clock mode (the paper's literal rule) always ends on the clock, says so, and is never cached
    clock = _solve(world, _counted(limit=0, time_limit_s=0.5), cache=True)
    assert clock.mode == "wall_clock" and clock.clock_bound and capsys.readouterr().err == ""
    assert not _route_cache.exists() or not list(_route_cache.glob("*.json"))


@pytest.mark.slow
def test_cache_can_be_switched_off(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HIMOS_CACHE_DIR", "off")
    assert route_cache_dir() is None
    world, params = _reef(24.0, seed=3), _counted()
    routes = [_solve(world, params, cache=True) for _ in range(2)]
    assert not any(r.cached for r in routes) and routes[1].cache_key == "" and not list(tmp_path.iterdir())
    monkeypatch.delenv("HIMOS_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert route_cache_dir() == tmp_path / "xdg" / "himos" / "with_prior"


# -- With Prior: the route budget route_c and the re-solve (issue 35) ---------------------------
@pytest.mark.slow
def test_route_c_sets_the_route_budget_and_each_directives_t_local():
    world = _reef(24.0, seed=3)
    routes = {c: _solve(world, _counted(route_c=c), budget=300.0) for c in (6.0, 3.0)}
    for c, route in routes.items():
        assert route.d_rem == pytest.approx(300.0 / c) and route.length <= route.d_rem + 1e-6
    assert routes[3.0].length > routes[6.0].length and routes[3.0].reward > routes[6.0].reward
    params = _counted(route_c=3.0)
    follower = RouteFollower(prior_graph(world.grid, params), routes[3.0], params)
    d = follower.plan(_START, None, 300.0)
    e = float(np.hypot(*(d.v_next - _START[:2])))
    assert d.t_local == pytest.approx(max(3.0 * e, params.global_planner.t_local_min))


@pytest.mark.slow
def test_with_prior_paper_flies_the_literal_rule_whatever_the_file_says():
    world = _reef(24.0, seed=3)
    params = _counted(route_c=2.5, resolve_ahead_s=30.0)
    planner, paper = make_planner("with_prior"), make_planner("with_prior_paper")
    assert paper.name == "with_prior_paper" and paper.needs_ground_truth
    ctx = MissionContext(world.grid, params, _START, 300.0, 0, truth=world)
    f, fp = planner.make_global(ctx), paper.make_global(ctx)
    assert f.route_c == 2.5 and f.resolver is not None
    assert fp.route_c == params.global_planner.c == 6.0 and fp.resolver is None
    assert paper.prior.d_rem == pytest.approx(300.0 / 6.0) and planner.prior.d_rem == pytest.approx(300.0 / 2.5)


def test_a_route_param_out_of_range_is_one_clear_error():
    for key, bad, message in (("route_c", 0.0, "with_prior.route_c must be a positive finite number, got 0.0"),
                              ("resolve_ahead_s", -1.0, "with_prior.resolve_ahead_s must be a number of seconds >= 0")):
        with pytest.raises(ParamError, match=message):
            dataclasses.replace(PARAMS.with_prior, **{key: bad}).check()


class _Resolver:
    """Stands in for the offline solve: records its calls, answers with the given routes in turn."""

    def __init__(self, routes):
        self.routes, self.calls = list(routes), []

    def __call__(self, xy, t_remaining, exclude):
        self.calls.append((tuple(np.round(xy, 3)), t_remaining, tuple(exclude)))
        return self.routes.pop(0)


def _route(graph, ids):
    """A route solved at its first node (no first leg)."""
    ids = np.asarray(ids, dtype=np.int64)
    pts = graph.centre[ids]
    length = path_length(pts[0], pts, np.arange(ids.size)) if ids.size else 0.0
    return PriorRoute(ids=ids, points=pts, reward=float(ids.size), length=length, d_rem=100.0, n_nodes=int(ids.size),
                      solve_s=0.0, solver="ils", ils_reward=float(ids.size), ortools_reward=-1.0)


def test_the_follower_re_solves_when_ahead_of_schedule_or_exhausted_and_stops_when_nothing_is_left():
    world = _reef(24.0, seed=3)
    params = _counted(route_c=4.0)
    graph = prior_graph(world.grid, params)
    ids = graph.micro_ids()
    first = _route(graph, ids[[0, 1, 2]])
    leg = float(np.hypot(*(graph.centre[ids[1]] - graph.centre[ids[0]])))
    assert leg == pytest.approx(2.0)                           # neighbours: the schedule leaves node 1 at 8 s
    resolver = _Resolver([_route(graph, ids[[5]]), _route(graph, ids[:0])])
    f = RouteFollower(graph, first, params, resolver=resolver, ahead_s=5.0, t_total=100.0)
    assert f.plan(graph.centre[ids[0]], None, 100.0).v_next_id == int(ids[0])   # t = 0: on schedule
    f.mark_visited(int(ids[0]))
    assert f.plan(graph.centre[ids[0]], None, 99.0).v_next_id == int(ids[1])    # left node 0 at 1 s, planned 0
    assert resolver.calls == []
    f.mark_visited(int(ids[1]))
    d = f.plan(graph.centre[ids[1]], None, 98.0)                # left node 1 at 2 s, planned 8: 6 s ahead
    assert d.v_next_id == int(ids[5]) and f.routes[-1][0] == pytest.approx(2.0)
    assert resolver.calls == [(tuple(np.round(graph.centre[ids[1]], 3)), 98.0, (int(ids[0]), int(ids[1])))]
    f.mark_visited(int(ids[5]))
    assert f.plan(graph.centre[ids[5]], None, 50.0).exhausted     # exhausted: asked, nothing left
    assert len(resolver.calls) == 2 and resolver.calls[1][2] == (int(ids[0]), int(ids[1]), int(ids[5]))
    assert f.resolver is None and f.plan(graph.centre[ids[5]], None, 30.0).exhausted   # and not asked again


@pytest.mark.slow
def test_a_re_solving_mission_records_its_routes_and_leaves_out_the_regions_left():
    world = _reef(20.0, seed=2)
    params = _counted(route_c=12.0, resolve_ahead_s=10.0)      # a short route, soon exhausted
    planner = WithPriorPlanner()
    res = run_mission(world, planner, np.array([3.0, 3.0, 0.0]), 90.0, 0, params)
    info = planner.record_extra()
    assert info["route_c"] == 12.0 and info["resolve_ahead_s"] == 10.0
    assert len(info["routes"]) >= 2 and info["routes"][0]["t"] == 0.0
    assert all(r["length_m"] <= r["d_m"] + 1e-6 for r in info["routes"])
    assert len(res.global_solve_s) == len(info["routes"])       # the first solve and every re-solve
    for t_route, route in planner.follower.routes[1:]:
        left_before = {node for t, node, _ in planner.reached if t <= t_route}
        assert left_before and not left_before & set(route.ids.tolist())
