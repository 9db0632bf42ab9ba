"""``global_planner.t_local_mode: dynamics`` (issue 26): T_local and the OP's budget from the vehicle model.

The paper's rule stays the default and bit-identical (``test_local_planner_identity.py`` flies its
missions; here: the directive fields and the OP without node costs).  The dynamics rule: T_local =
reach time + dwell, the dwell zero where there is no habitat, the OP's route cost in seconds within
T_rem, and a short mission that repeats from its seed.
"""
from __future__ import annotations

import dataclasses
import itertools
import math

import himos_core  # noqa: F401  (before numpy: single-threaded BLAS, as in `himos run`)
import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.planner_api import reach_radius
from himos_core.sensors import flc_model, fls_model
from himos_core.vehicle import reach_time_lower_bound
from himos_core.world.grid import GridSpec
from himos_planning.belief import Belief
from himos_planning.global_planner import GlobalPlanner, solve_op
from himos_planning.global_planner.time_budget import (dwell_time, expected_unsampled_targets, op_costs,
                                                       route_time, vehicle_model_of)

PARAMS = load_params()
DYN = dataclasses.replace(PARAMS, global_planner=dataclasses.replace(PARAMS.global_planner, t_local_mode="dynamics",
                                                                     ils_time_cap=60.0))
L_MIN, L_MAX = PARAMS.belief.l_min, PARAMS.belief.l_max
MODEL = vehicle_model_of(PARAMS)


def grid_m(side_m: float) -> GridSpec:
    return GridSpec(width=int(round(side_m / 0.25)), height=int(round(side_m / 0.25)), resolution=0.25)


def belief_for(grid: GridSpec) -> Belief:
    return Belief(grid, PARAMS.belief, fls_model(PARAMS), flc_model(PARAMS))


def _patchy(grid: GridSpec) -> Belief:
    """Confident sand everywhere but a 4 m x 4 m hard patch at (8..12, 8..12) m with two seen corals."""
    b = belief_for(grid)
    b.l_s[:] = L_MIN
    rows, cols = np.divmod(np.arange(grid.size), grid.width)
    patch = (rows >= 32) & (rows < 48) & (cols >= 32) & (cols < 48)
    b.l_s[patch] = L_MAX
    b.l_c[patch] = L_MIN                            # the FLC saw the patch: no coral ...
    coral = patch & (rows < 34) & (cols < 34)       # ... but in a 0.5 m corner: 4 cells of coral
    b.l_c[coral] = L_MAX
    return b


def test_the_model_is_table_one():
    assert (MODEL.dt, MODEL.v_max, MODEL.omega_max, MODEL.dlc_side) == (0.5, 0.5, 1.0, 1.0)
    assert vehicle_model_of(PARAMS.global_planner) == MODEL          # a bare block: Tab. I


def test_the_dwell_term_is_zero_for_a_region_without_habitat():
    grid = grid_m(20.0)
    planner = GlobalPlanner(grid, DYN)
    belief = _patchy(grid)
    g = planner.graph
    g.force_split(np.arange(g.n_macro))
    ids, mu, _ = planner.posterior(belief.substrate_prob())
    n_exp, n_open = expected_unsampled_targets(g, ids, mu, belief)
    dwell = dwell_time(n_exp, n_open, grid.resolution, MODEL)
    centre = g.centre[ids]
    on_patch = np.all((centre > 8.0) & (centre < 12.0), axis=1)
    # no habitat (confirmed sand, B^S ~ 1e-3; the FLC has not looked, B^C = 0.5): no expected target
    # worth a step, so no dwell at all - although the GP's smooth mean reaches ~0.17 next to the patch
    assert np.all(dwell[~on_patch] == 0.0) and np.all(n_exp[~on_patch] * 2.0 < MODEL.dt)
    assert mu[~on_patch].max() > 0.1
    # an observed (micro) region counts the belief's own expectation, sum of P(c=1 | z) over its cells
    p_c = belief.target_prob()
    for k in range(ids.size):
        assert n_exp[k] == pytest.approx(p_c[g.micro_label == ids[k]].sum(), rel=1e-12)
    # the patch's corner region holds the 4 coral cells: ~4 expected targets, 2 s each, capped by one
    # sweep of the 2 m region (4 m^2 at 0.5 m^2/s = 8 s)
    corner = int(np.flatnonzero(on_patch & np.all(centre < 10.0, axis=1))[0])
    assert 4.0 < n_exp[corner] < 4.1 and n_open[corner] == 64
    assert dwell[corner] == 8.0
    # an unobserved (macro) region takes the GP's prediction: clip(mu, 0, 1) x sum of B^C
    macro = np.arange(4)
    n_m, o_m = expected_unsampled_targets(g, macro, np.array([0.5, -0.2, 1.3, 0.0]), belief)
    sum_c = np.array([(1.0 / (1.0 + np.exp(-belief.l_c.astype(np.float64))))[g.macro_label == m].sum() for m in macro])
    assert n_m == pytest.approx(np.array([0.5, 0.0, 1.0, 0.0]) * sum_c, rel=1e-12) and np.all(o_m == 256)
    # once the DLC has seen those cells, nothing is left to sample there
    rows, cols = np.divmod(np.arange(grid.size), grid.width)
    belief.dlc_covered[(rows >= 32) & (rows < 40) & (cols >= 32) & (cols < 40)] = True
    n2, o2 = expected_unsampled_targets(g, ids, mu, belief)
    assert n2[corner] == 0.0 and o2[corner] == 0.0 and dwell_time(n2, o2, 0.25, MODEL)[corner] == 0.0
    # a bare substrate array carries no coral layer: the mode says so in one line
    with pytest.raises(ValueError, match="coral layer"):
        expected_unsampled_targets(g, ids, mu, belief.substrate_prob())


def test_a_dynamics_directive_is_reach_plus_dwell_and_its_route_fits_t_rem_in_seconds():
    grid = grid_m(20.0)
    belief = _patchy(grid)
    pose = np.array([3.0, 3.0, -2.5])                       # facing away from the patch
    planner = GlobalPlanner(grid, DYN, seed=1)
    g = planner.graph
    g.force_split(np.arange(g.n_macro))    # the confident belief splits every region anyway
    own = g.node_at(pose, "micro")
    planner.mark_visited(own)              # the region around the vehicle (T_reach = 0) is not the question
    d = planner.plan(pose, belief, 600.0)
    assert not d.exhausted and d.t_local == d.t_reach + d.t_dwell
    bound = reach_time_lower_bound(pose, g.centre[[d.v_next_id]], [d.reach_radius], 0.5, 1.0)[0]
    assert d.t_reach == MODEL.dt * math.ceil(bound / MODEL.dt - 1e-9) and d.t_reach >= bound > 0
    assert d.t_reach % MODEL.dt == 0.0 and d.t_dwell % MODEL.dt == 0.0
    assert d.stats.d_rem == 600.0                           # the OP's budget is T_rem itself [s]
    # the route's cost in the same model: first leg = T_local, later legs d / v_max + dwell, <= T_rem
    ids, mu, _ = planner.posterior(belief.substrate_prob())
    pos = {int(i): k for k, i in enumerate(ids)}
    route = [pos[d.v_next_id]] + [pos[int(i)] for i in d.route_ids]
    radii = np.array([reach_radius(DYN.global_planner, h) for h in g.half_size[ids]])
    t_reach = MODEL.dt * np.ceil(reach_time_lower_bound(pose, g.centre[ids], radii, 0.5, 1.0) / MODEL.dt - 1e-9)
    dwell = dwell_time(*expected_unsampled_targets(g, ids, mu, belief), 0.25, MODEL)
    start, edge, end = op_costs(t_reach, dwell, g.distances(ids, ids), MODEL.v_max)
    assert start[route[0]] + end[route[0]] == pytest.approx(d.t_local)
    cost = route_time(start, edge, end, route)
    legs = np.linalg.norm(np.diff(g.centre[ids][route], axis=0), axis=1).sum() / MODEL.v_max
    assert cost == pytest.approx(t_reach[route[0]] + legs + dwell[route].sum()) and cost <= 600.0 + 1e-6
    # T_rem shorter than any leg (every region 1 m away or more: T_reach >= 2 s): capped at T_rem,
    # towards the rewarding region of least reach time
    p_short = GlobalPlanner(grid, DYN, seed=1)
    p_short.graph.force_split(np.arange(g.n_macro))
    p_short.mark_visited(own)
    short = p_short.plan(pose, belief, 1.0)
    assert short.over_budget and short.t_local == 1.0 and short.t_reach >= 2.0
    # paper mode on the same inputs: Alg. 1's fields, no reach / dwell split
    paper = GlobalPlanner(grid, PARAMS, seed=1).plan(pose, belief, 600.0)
    assert paper.t_reach == paper.t_dwell == 0.0 and paper.stats.d_rem == pytest.approx(100.0)
    e = float(np.hypot(*(paper.v_next - pose[:2])))
    assert paper.t_local == pytest.approx(max(PARAMS.global_planner.c * e, PARAMS.global_planner.t_local_min))


def _brute_force_with_end_cost(start_c, dist, end_c, rewards, budget) -> float:
    best = 0.0
    n = rewards.size
    for k in range(1, n + 1):
        for path in itertools.permutations(range(n), k):
            cost = start_c[path[0]] + sum(dist[a, b] for a, b in zip(path, path[1:])) + end_c[path[-1]]
            if cost <= budget + 1e-9:
                best = max(best, float(rewards[list(path)].sum()))
    return best


def test_the_op_with_node_costs_finds_the_optimum_and_without_them_is_unchanged():
    rng = np.random.default_rng(26)
    for trial in range(25):
        n = int(rng.integers(2, 7))
        pts = rng.uniform(0, 20, (n, 2))
        xy = rng.uniform(0, 20, 2)
        r = rng.uniform(0.1, 2.0, n)
        t_reach = np.hypot(*(pts - xy).T) / 0.5
        dwell = rng.choice([0.0, 2.0, 8.0], n)
        start, edge, end = op_costs(t_reach, dwell, np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1)), 0.5)
        budget = float(rng.uniform(10.0, 80.0))
        res = solve_op(xy, pts, r, budget, np.random.default_rng(trial), dist=edge, start_dist=start, end_cost=end,
                       time_cap=60.0)
        assert res.reward == pytest.approx(_brute_force_with_end_cost(start, edge, end, r, budget), abs=1e-9), trial
        assert route_time(start, edge, end, res.route) <= budget + 1e-9
        # no node costs: exactly the paper's search (route, rounds, work), whether None or zeros
        a = solve_op(xy, pts, r, budget / 6.0, np.random.default_rng(trial), time_cap=60.0)
        b = solve_op(xy, pts, r, budget / 6.0, np.random.default_rng(trial), time_cap=60.0, end_cost=np.zeros(n))
        assert np.array_equal(a.route, b.route) and (a.iterations, a.work, a.length) == (b.iterations, b.work, b.length)


def test_with_prior_keeps_its_route_rule_in_both_modes():
    from himos_planning.baselines.with_prior.follower import RouteFollower
    from himos_planning.baselines.with_prior.route import PriorRoute, prior_graph

    grid = grid_m(12.0)
    graph = prior_graph(grid, DYN)
    ids = graph.micro_ids()[[5, 9]]
    route = PriorRoute(ids=ids, points=graph.centre[ids], reward=1.0, length=1.0, d_rem=100.0, n_nodes=2,
                       solve_s=0.0, solver="ils", ils_reward=1.0, ortools_reward=1.0)
    d = RouteFollower(graph, route, DYN).plan(np.array([1.0, 1.0, 3.0]), None, 600.0)
    e = float(np.hypot(*(graph.centre[ids[0]] - [1.0, 1.0])))
    # T_local = route_c ||e_next|| (issue 35: the route's own factor), whatever the t_local_mode
    assert d.t_local == pytest.approx(max(DYN.with_prior.route_c * e, 12.0)) and d.t_reach == d.t_dwell == 0.0


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_short_dynamics_mission_runs_and_repeats_from_its_seed():
    from himos_core.world.catalogue import resolve_map_path, suite_start_poses
    from himos_core.world.map_io import load_map
    from himos_planning.hierarchy import HimosPlanner
    from himos_sim.runner.mission import run_mission

    world = load_map(resolve_map_path("paper_tune_hard_01"))
    start = np.array(suite_start_poses("paper_tune_hard_01")[0])
    runs = []
    for _ in range(2):
        planner = HimosPlanner()
        res = run_mission(world, planner, start, 60.0, 3, DYN)
        runs.append((res, planner.directive_log()))
    (a, log_a), (b, log_b) = runs
    assert a.trajectory == b.trajectory and a.timeline == b.timeline and log_a == log_b
    assert len(log_a) >= 2
    for rec in log_a:
        if not rec["exhausted"]:
            assert rec["t_local"] == pytest.approx(min(rec.get("t_reach", 0.0) + rec.get("t_dwell", 0.0),
                                                       60.0 - rec["t"]))
    assert any("t_reach" in rec for rec in log_a)
