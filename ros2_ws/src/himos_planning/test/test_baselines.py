"""The MCTS and With Prior baselines (HIMoS Sec. VI)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from himos_core.params import ParamError, load_params, params_from_dict
from himos_core.planner_api import MissionContext
from himos_core.sensors import SquareFootprint, flc_model, fls_model
from himos_core.vehicle import step
from himos_core.world.grid import GridSpec, SeabedWorld
from himos_planning.baselines.mcts import ACTIONS, MctsPlanner
from himos_planning.baselines.with_prior import (RouteFollower, WithPriorPlanner, plan_prior_route, prior_graph,
                                                 solve_prior_op)
from himos_planning.belief import Belief
from himos_planning.global_planner import solve_op_brute_force
from himos_planning.global_planner.op_solver import path_length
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
    for name in ("mcts", "mcts_cheap", "with_prior"):
        assert name in PLANNERS and make_planner(name).name == name
    cheap, default = make_planner("mcts_cheap"), make_planner("mcts")
    for p in (cheap, default):
        p.reset(MissionContext(grid, PARAMS, np.array([5.0, 5.0, 0.0]), 10.0, 0))
    assert cheap.sims == PARAMS.mcts.sims_cheap < default.sims == PARAMS.mcts.sims


def test_mcts_and_with_prior_param_blocks_are_validated():
    assert PARAMS.mcts.sims > PARAMS.mcts.sims_cheap > 0 and PARAMS.with_prior.time_limit_s > 0
    for block, key, bad in (("mcts", "discount", 1.5), ("mcts", "depth", 0), ("mcts", "c_uct", -1.0),
                            ("mcts", "rollout_forward", 2.0), ("mcts", "batch", 0),
                            ("with_prior", "time_limit_s", 0.0)):
        with pytest.raises(ParamError, match=f"{block}.{key}"):
            params_from_dict({block: {key: bad}})


# -- With Prior -----------------------------------------------------------------------------------
def _reef(size_m: float = 20.0, seed: int = 1) -> SeabedWorld:
    """Blocky substrate (2 m patches) with sparse targets on it."""
    n = int(size_m / 0.25)
    grid = GridSpec(n, n, 0.25)
    rng = np.random.default_rng(seed)
    blocks = rng.random((n // 8, n // 8)) < 0.35
    s = np.kron(blocks, np.ones((8, 8), dtype=bool))
    return SeabedWorld(grid, s, s & (rng.random(grid.shape) < 0.05), name="reef")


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
    assert route.d_rem == pytest.approx(300.0 / PARAMS.global_planner.c)
    assert route.length <= route.d_rem + 1e-6
    assert path_length(np.array([3.0, 3.0]), graph.centre[route.ids], np.arange(len(route.ids))) <= route.d_rem + 1e-6
    # every routed region holds hard substrate; with blocky 2 m patches the reward is 1 per region
    assert route.ids.size > 0 and route.reward == pytest.approx(route.ids.size)
    assert route.reward >= route.ils_reward - 1e-9 or route.solver == "ils"


def test_with_prior_leaves_route_nodes_in_route_order_at_the_tuned_weight():
    # At the parameter file's (tuned) terminal weight many directives end by timeout (35 % on the
    # tuning maps, README departures); the follower must still leave the route in its order.
    world = _reef(20.0, seed=2)
    params = dataclasses.replace(PARAMS, with_prior=dataclasses.replace(PARAMS.with_prior, time_limit_s=1.0))
    planner = WithPriorPlanner()
    run_mission(world, planner, np.array([3.0, 3.0, 0.0]), 90.0, 0, params)
    follower = planner.follower
    assert follower.marked == planner.prior.ids[:len(follower.marked)].tolist() and len(follower.marked) >= 3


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
