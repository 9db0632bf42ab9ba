"""Global Planner (HIMoS Sec. IV, Alg. 1): graph, node statistics, GP, reward, OP and the planner."""
from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
import yaml

from himos_core.params import load_params
from himos_core.planner_api import Directive
from himos_core.sensors import flc_model, fls_model
from himos_core.world.grid import GridSpec
from himos_planning.belief import Belief
from himos_planning.global_planner import (GlobalPlanner, GlobalPlannerParams, MultiResolutionGraph,
                                           ParamError, aggregate_node_stats, calc_info_reward,
                                           global_params_from_dict, path_length, solve_op,
                                           solve_op_brute_force, solve_op_exact, train_gp)
from himos_planning.global_planner.gp import sq_exp_kernel

P = GlobalPlannerParams()
#: for tests of exact results: the wall-clock safety cap must not bind on a loaded machine
P_NOCAP = dataclasses.replace(P, ils_time_cap=60.0)
RES = 0.25


def grid_m(width_m: float, height_m: float | None = None) -> GridSpec:
    h = width_m if height_m is None else height_m
    return GridSpec(width=int(round(width_m / RES)), height=int(round(h / RES)), resolution=RES)


def graph_for(grid: GridSpec) -> MultiResolutionGraph:
    return MultiResolutionGraph(grid, P.macro_size, P.micro_size, P.split_threshold)


def p_for_variance(v: float) -> float:
    """The probability p <= 0.5 with Bernoulli variance p (1 - p) = v."""
    return 0.5 * (1.0 - math.sqrt(1.0 - 4.0 * v))


def belief_with(grid: GridSpec, prob: np.ndarray) -> Belief:
    """A real Belief whose B^S equals ``prob`` (up to float32 log-odds)."""
    params = load_params()
    b = Belief(grid, params.belief, fls_model(params), flc_model(params))
    p = np.clip(np.asarray(prob, dtype=np.float64).ravel(), 1e-3, 1 - 1e-3)
    b.l_s[:] = np.log(p / (1.0 - p)).astype(np.float32)
    return b


# -- graph ---------------------------------------------------------------------------------
@pytest.mark.parametrize("w_m,h_m", [(50.0, 50.0), (49.0, 49.0), (4.0, 4.0), (3.0, 3.0), (10.25, 6.5), (9.25, 13.0)])
def test_regions_tile_the_map_before_and_after_splits(w_m, h_m):
    grid = grid_m(w_m, h_m)
    g = graph_for(grid)
    rng = np.random.default_rng(0)
    for stage in ("none", "random", "all"):
        if stage == "random":
            g.force_split(rng.choice(g.n_macro, size=max(1, g.n_macro // 3), replace=False))
        elif stage == "all":
            g.force_split(np.arange(g.n_macro))
        cover = g.coverage_count()
        assert cover.min() == 1 and cover.max() == 1, stage           # every cell in exactly one region
        ids = g.active_ids()
        assert g.area[ids].sum() == pytest.approx(grid.width * grid.height * RES * RES)
        labels = g.region_labels()
        assert np.all(g.active[labels])                                # the label image agrees with V_opt
        for i in ids:                                                  # ... and with the boxes
            r0, r1, c0, c1 = g.bounds[i]
            assert np.all(labels.reshape(grid.shape)[r0:r1, c0:c1] == i)
        # every centroid lies inside the map and inside its own region
        x0, x1, y0, y1 = grid.extent
        c = g.centre[ids]
        assert np.all((c[:, 0] > x0) & (c[:, 0] < x1) & (c[:, 1] > y0) & (c[:, 1] < y1))
        assert [g.node_at(p, g.level(i)) for p, i in zip(c, ids)] == list(ids)


def test_node_ids_and_geometry_come_from_grid_position():
    g = graph_for(grid_m(50.0))                 # 200 cells: 12 full + 1 partial (2 m) macro per side
    assert (g.n_macro_rows, g.n_macro_cols, g.n_micro_rows, g.n_micro_cols) == (13, 13, 25, 25)
    full = g.node(1 * 13 + 2)                    # macro (R=1, C=2)
    assert full.level == "macro" and full.centre == (10.0, 6.0) and full.half_size == 2.0 and full.area == 16.0
    edge = g.node(12)                            # macro (0, 12): x in [48, 50]
    assert edge.centre == (49.0, 2.0) and edge.half_size == 1.0 and edge.area == 8.0
    assert list(g.children(12)) == [g.n_macro + 24, g.n_macro + 25 + 24]   # only two micro children
    micro = g.node(g.n_macro + 3 * 25 + 4)       # micro (r=3, c=4)
    assert micro.level == "micro" and micro.centre == (9.0, 7.0) and micro.half_size == 1.0 and micro.area == 4.0
    assert sorted(g.children(g.parent[micro.id])) == sorted(
        g.n_macro + np.array([2 * 25 + 4, 2 * 25 + 5, 3 * 25 + 4, 3 * 25 + 5]))
    assert micro.cells(g.grid.width).size == 64
    # ids do not change when regions split
    before = g.centre.copy()
    g.force_split([0, 14, 100])
    assert np.array_equal(g.centre, before) and g.node(micro.id) == micro


def test_split_happens_exactly_below_the_threshold_and_never_reverts():
    grid = grid_m(12.0)                          # 3 x 3 macro regions
    g = graph_for(grid)
    thr = P.split_threshold
    var = np.full(grid.size, 0.25)
    m_lo, m_eq, m_hi = 0, 4, 8
    for m, v in ((m_lo, thr * (1 - 1e-9)), (m_eq, thr), (m_hi, thr * (1 + 1e-9))):
        var[g.macro_label == m] = v
    assert g.macro_uncertainty(var)[m_lo] < thr < g.macro_uncertainty(var)[m_hi]
    assert list(g.update(var)) == [m_lo]          # strictly below splits; at / above does not
    assert g.split[m_lo] and not g.split[m_eq] and not g.split[m_hi]
    # the same through a real Belief (float32 log-odds): just below / just above by 1e-4
    b_grid = grid_m(8.0)
    bg = graph_for(b_grid)
    prob = np.full(b_grid.size, 0.5)
    prob[bg.macro_label == 0] = p_for_variance(thr - 1e-4)
    prob[bg.macro_label == 1] = p_for_variance(thr + 1e-4)
    planner = GlobalPlanner(b_grid, P)
    planner.plan([1.0, 1.0], belief_with(b_grid, prob), 100.0)
    assert list(np.flatnonzero(planner.graph.split)) == [0]
    # uncertainty rises again (e.g. contradicting evidence): the split stays
    assert g.update(np.full(grid.size, 0.25)).size == 0
    assert g.split[m_lo] and g.active[g.children(m_lo)].all() and not g.active[m_lo]
    planner.plan([1.0, 1.0], np.full(b_grid.size, 0.5), 100.0)
    assert list(np.flatnonzero(planner.graph.split)) == [0]


def test_aggregate_node_stats_equals_per_region_means():
    grid = grid_m(9.25, 6.5)                     # partial regions on both axes
    g = graph_for(grid)
    g.force_split(np.arange(g.n_macro))
    rng = np.random.default_rng(3)
    prob = rng.random(grid.size)
    var = prob * (1 - prob)
    st = aggregate_node_stats(g, prob, var)
    assert np.array_equal(st.ids, g.micro_ids())
    for k, i in enumerate(st.ids):
        cells = g.node(i).cells(grid.width)
        assert st.rho[k] == pytest.approx(prob[cells].mean(), abs=1e-12)
        assert st.nu2[k] == pytest.approx(var[cells].mean(), abs=1e-12)
    assert np.array_equal(st.points, g.centre[st.ids])


# -- GP ------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(6))
def test_gp_posterior_equals_dense_inverse(seed):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 16))
    X = rng.uniform(0, 20, (m, 2))
    rho = rng.random(m)
    nu2 = rng.uniform(0.0, 0.25, m)
    Xs = np.vstack([X, rng.uniform(-5, 25, (20, 2))])
    ell, sf2, m0, jit = 4.0, 0.25, 0.5, 1e-8
    gp = train_gp(X, rho, nu2, ell, sf2, m0, jit)
    mu, s2 = gp.predict(Xs)

    def k(a, b):
        d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)
        return sf2 * np.exp(-d2 / (2 * ell * ell))

    inv = np.linalg.inv(k(X, X) + np.diag(nu2) + jit * np.eye(m))
    ks = k(X, Xs)
    mu_ref = m0 + ks.T @ inv @ (rho - m0)
    s2_ref = sf2 - np.einsum("ij,ik,kj->j", ks, inv, ks)
    assert np.max(np.abs(mu - mu_ref)) < 1e-9
    assert np.max(np.abs(s2 - np.maximum(s2_ref, 0.0))) < 1e-9


def test_gp_sigma_is_high_where_sparsely_observed_and_low_where_pinned():
    # two 3 x 3 blocks of micro nodes: one thoroughly observed (nu^2 = 0.005), one barely (0.2)
    xs = np.arange(3) * 2.0
    block = np.array([(x, y) for x in xs for y in xs])
    X = np.vstack([block, block + [20.0, 0.0]])
    nu2 = np.r_[np.full(9, 0.005), np.full(9, 0.2)]
    rho = np.r_[np.full(9, 0.9), np.full(9, 0.9)]
    m0 = 0.5   # the general form mu = m0 + k^T (K + R)^-1 (rho - m0); the default m0 = 0 is tested below
    gp = train_gp(X, rho, nu2, P.gp_length_scale, P.gp_signal_variance, m0, P.gp_jitter)
    mu, s2 = gp.predict(X)
    assert s2[:9].max() < s2[9:].min()                     # pinned vs sparsely observed
    assert s2[:9].max() < 0.01 and abs(mu[4] - 0.9) < 0.03
    far_mu, far_s2 = gp.predict(np.array([[200.0, 200.0]]))
    assert far_s2[0] == pytest.approx(P.gp_signal_variance, abs=1e-12)   # far from data: prior
    assert far_mu[0] == pytest.approx(m0, abs=1e-12)
    near, mid = gp.predict(np.array([[4.0, 8.0], [4.0, 14.0]]))[1]
    assert s2[:9].max() < near < mid < P.gp_signal_variance


def test_gp_without_micro_nodes_is_the_prior():
    gp = train_gp(np.zeros((0, 2)), [], [], 4.0, 0.25, 0.5, 1e-8)
    mu, s2 = gp.predict(np.array([[1.0, 2.0], [3.0, 4.0]]))
    assert np.all(mu == 0.5) and np.all(s2 == 0.25)
    grid = grid_m(20.0)
    planner = GlobalPlanner(grid, P)
    ids, mu, s2 = planner.posterior(np.full(grid.size, 0.5))
    # the default prior mean is the paper's zero (Eq. 5): an unexplored node earns beta sigma only
    assert ids.size == planner.graph.n_macro and np.all(mu == 0.0) and np.all(s2 == 0.25)
    r = calc_info_reward(mu, s2, planner.graph.area[ids], np.zeros(ids.size, bool), P.beta, P.micro_size)
    assert np.allclose(r, (0.0 + 0.6 * 0.5) * 4.0)


def test_default_gp_mean_is_the_papers_formula():
    # mu = k^T (K + R)^-1 rho (Sec. IV-B), with the parameter file's values, on a planner posterior
    assert P.gp_prior_mean == 0.0
    grid = grid_m(12.0)
    planner = GlobalPlanner(grid, P)
    rng = np.random.default_rng(3)
    prob = np.full(grid.size, 0.5)
    prob[: grid.size // 2] = rng.uniform(0.0, 1.0, grid.size // 2)
    planner.graph.force_split(planner.graph.active_ids()[planner.graph.is_macro[planner.graph.active_ids()]][:4])
    ids, mu, _ = planner.posterior(prob)
    from himos_planning.global_planner.node_stats import aggregate_node_stats
    st = aggregate_node_stats(planner.graph, prob, prob * (1.0 - prob))
    k = sq_exp_kernel(st.points, st.points, P.gp_length_scale, P.gp_signal_variance)
    ks = sq_exp_kernel(st.points, planner.graph.centre[ids], P.gp_length_scale, P.gp_signal_variance)
    mu_ref = ks.T @ np.linalg.solve(k + np.diag(st.nu2) + P.gp_jitter * np.eye(len(st.rho)), st.rho)
    assert st.rho.size > 0 and np.max(np.abs(mu - mu_ref)) < 1e-9


def test_kernel_is_squared_exponential():
    k = sq_exp_kernel(np.array([[0.0, 0.0]]), np.array([[3.0, 4.0], [0.0, 0.0]]), 4.0, 0.25)
    assert k[0, 0] == pytest.approx(0.25 * math.exp(-25.0 / 32.0)) and k[0, 1] == 0.25


# -- reward --------------------------------------------------------------------------------
def test_reward_eq5_area_weight_and_visited_filter():
    mu = np.array([0.3, 0.3, 1.2, -0.1, 0.8])
    s2 = np.array([0.04, 0.04, 0.0, 0.01, 0.09])
    area = np.array([4.0, 16.0, 4.0, 4.0, 8.0])
    visited = np.array([False, False, False, False, True])
    r = calc_info_reward(mu, s2, area, visited, 0.6, 2.0)
    assert r == pytest.approx([0.3 + 0.12, 4 * (0.3 + 0.12), 1.0, 0.06, 0.0])


# -- OP ------------------------------------------------------------------------------------
def _random_instance(rng, n_max=9):
    n = int(rng.integers(1, n_max + 1))
    pts = rng.uniform(0, 10, (n, 2))
    start = rng.uniform(0, 10, 2)
    r = rng.uniform(0.1, 4.0, n)
    if rng.random() < 0.3:
        r[rng.random(n) < 0.3] = 0.0          # visited nodes
    if rng.random() < 0.3:
        r = np.round(r)                        # ties
    return start, pts, r, float(rng.uniform(0.0, 30.0))


def _enumerate(start, pts, r, budget):
    best = 0.0
    for size in range(1, len(r) + 1):
        for perm in itertools.permutations(range(len(r)), size):
            if path_length(start, pts, perm) <= budget + 1e-9:
                best = max(best, float(r[list(perm)].sum()))
    return best


def test_brute_force_and_dp_agree_with_plain_enumeration():
    rng = np.random.default_rng(11)
    for _ in range(12):
        start, pts, r, budget = _random_instance(rng, n_max=6)
        ref = _enumerate(start, pts, r, budget)
        assert solve_op_brute_force(start, pts, r, budget).reward == pytest.approx(ref, abs=1e-9)
        assert solve_op_exact(start, pts, r, budget).reward == pytest.approx(ref, abs=1e-9)


def test_ils_matches_brute_force_on_small_instances():
    rng = np.random.default_rng(2024)
    sizes = []
    for trial in range(40):
        start, pts, r, budget = _random_instance(rng)
        exact = solve_op_brute_force(start, pts, r, budget)
        res = solve_op(start, pts, r, budget, np.random.default_rng(trial), time_cap=60.0)
        assert res.reward == pytest.approx(exact.reward, abs=1e-9), trial
        assert res.length <= budget + 1e-9 and path_length(start, pts, res.route) == pytest.approx(res.length)
        assert len(set(res.route.tolist())) == res.route.size             # distinct nodes
        assert np.all(r[res.route] > 0)                                   # visited (r = 0) add nothing
        assert solve_op_exact(start, pts, r, budget).reward == pytest.approx(exact.reward, abs=1e-9)
        sizes.append(pts.shape[0])
    assert max(sizes) == 9


def test_ils_routes_respect_the_budget_on_large_instances():
    rng = np.random.default_rng(5)
    for n, budget in ((150, 40.0), (400, 120.0), (700, 60.0)):
        pts = rng.uniform(0, 50, (n, 2))
        r = rng.uniform(0, 2, n) * (rng.random(n) < 0.8)
        res = solve_op(np.array([25.0, 25.0]), pts, r, budget, np.random.default_rng(0))
        assert 0 < res.length <= budget + 1e-9
        assert path_length([25.0, 25.0], pts, res.route) == pytest.approx(res.length)
        assert len(set(res.route.tolist())) == res.route.size and np.all(r[res.route] > 0)
        assert res.reward == pytest.approx(r[res.route].sum())


def _same_result(a, b) -> bool:
    return (np.array_equal(a.route, b.route) and a.reward == b.reward and a.length == b.length
            and a.iterations == b.iterations and a.n_candidates == b.n_candidates and a.work == b.work)


@pytest.mark.parametrize("seed", range(6))
def test_compiled_ils_takes_the_numpy_searchs_path(seed):
    """Issue 23: the compiled moves (op.compiled) evaluate the same entries in the same order and
    pick the same moves as the numpy search, so route, length (to the bit), ILS rounds and the
    work counter are equal - also when the work budget cuts the search, as in every online call."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(20, 500))
    pts = rng.uniform(0, 50, (n, 2))
    r = rng.uniform(0, 4, n) * (rng.random(n) < 0.7)
    start, budget = rng.uniform(0, 50, 2), float(rng.uniform(10, 250))
    for work_budget in (15e6, 2e6):
        kw = dict(max_iterations=P.ils_max_iterations, patience=P.ils_patience, grasp_starts=P.grasp_starts,
                  rcl_size=P.grasp_rcl_size, perturb_max=P.perturb_max, work_budget=work_budget, time_cap=60.0)
        a = solve_op(start, pts, r, budget, np.random.default_rng(seed), compiled=True, **kw)
        b = solve_op(start, pts, r, budget, np.random.default_rng(seed), compiled=False, **kw)
        assert _same_result(a, b), (n, budget, work_budget)
        assert a.route.size > 0


@pytest.mark.parametrize("seed", range(4))
def test_compiled_ils_takes_the_numpy_searchs_path_with_end_costs_and_candidate_lists(seed):
    """The compiled local search (one call per descent) and the compiled GRASP construction (the
    restricted candidate list and its draw in numpy between compiled steps) against the numpy
    search: with node costs split onto the edges and the path end (t_local_mode 'dynamics', as
    time_budget.op_costs builds them), with lists of 1 to 6 nodes and more GRASP starts."""
    from himos_planning.global_planner.time_budget import op_costs

    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(20, 400))
    pts = rng.uniform(0, 50, (n, 2))
    r = rng.uniform(0, 4, n) * (rng.random(n) < 0.7)
    start = rng.uniform(0, 50, 2)
    dwell = np.floor(rng.uniform(0, 8, n) * (rng.random(n) < 0.6) / 0.5) * 0.5
    reach = np.hypot(*(pts - start).T) / 0.5
    c_start, c_edge, c_end = op_costs(reach, dwell, np.hypot(*(pts[:, None] - pts[None, :]).transpose(2, 0, 1)), 0.5)
    budget = float(rng.uniform(30, 500))
    for rcl, starts in ((1, 2), (3, 2), (6, 4)):
        kw = dict(max_iterations=P.ils_max_iterations, patience=P.ils_patience, grasp_starts=starts,
                  rcl_size=rcl, perturb_max=P.perturb_max, work_budget=15e6, time_cap=60.0,
                  dist=c_edge, start_dist=c_start, end_cost=c_end)
        a = solve_op(start, pts, r, budget, np.random.default_rng(seed), compiled=True, **kw)
        b = solve_op(start, pts, r, budget, np.random.default_rng(seed), compiled=False, **kw)
        assert _same_result(a, b), (n, budget, rcl)
        assert a.route.size > 0


def test_compiled_sums_and_gathers_equal_numpy_bit_for_bit():
    """op.compiled.sums.pairwise_sum is numpy's summation order (route lengths and rewards of the ILS),
    graph.gather is numpy's two-step fancy indexing, values and memory order (the GP's Cholesky and
    triangular solve take another LAPACK path on another order)."""
    from himos_planning.global_planner.graph import gather
    from himos_planning.global_planner.op.compiled import sums

    rng = np.random.default_rng(5)
    for t in range(3000):
        n = int(rng.integers(0, 2500)) if t % 10 == 0 else int(rng.integers(0, 300))
        a = rng.uniform(0, 10, n) * 10.0 ** rng.uniform(-3, 3)
        assert sums.pairwise_sum(a) == float(a.sum()), n
    E = rng.uniform(0, 5, (302, 302))
    r = rng.uniform(0, 4, 302)
    for k in (2, 5, 9, 130, 302):
        seq = rng.permutation(302)[:k]
        assert sums.route_length(E, seq) == float(E[seq[:-1], seq[1:]].sum())
        assert sums.route_reward(r, seq) == float(r[seq].sum())
    for rows, cols in ((np.sort(rng.choice(302, 40, replace=False)), np.arange(302)),
                       (np.arange(5), np.sort(rng.choice(302, 17, replace=False))), (np.arange(0), np.arange(3))):
        for mat, symmetric in ((E, False), (E + E.T, True)):
            ref = mat[rows][:, cols]
            got = gather(mat, rows, cols, symmetric)
            assert np.array_equal(ref, got)
            assert (ref.flags.c_contiguous, ref.flags.f_contiguous) == (got.flags.c_contiguous, got.flags.f_contiguous)
    # the planner's caches are symmetric bit for bit, so their gathers read rows in memory order
    planner = GlobalPlanner(grid_m(20.0), P)
    planner.plan([3.0, 4.0], np.full(planner.grid.size, 0.5), 600.0)
    planner._kernel(np.arange(3), np.arange(4))
    assert planner._kernel.symmetric and planner.graph._dist.symmetric



def test_pair_cache_serves_what_its_function_gives_bit_for_bit():
    """PairCache (graph distances, GP kernel) from its all-pairs matrix equals the function on the
    gathered points, with the memory layout of ``matrix[a][:, b]``, and so does the function's own
    answer above its limit."""
    from scipy.spatial.distance import cdist

    from himos_planning.global_planner.graph import PairCache

    rng = np.random.default_rng(11)
    points = rng.uniform(0.0, 50.0, (120, 2))
    kernel = lambda pa, pb: sq_exp_kernel(pa, pb, 7.5, 0.8)  # noqa: E731
    calls = []
    for f in (cdist, kernel):
        cached, direct = PairCache(points, f, 120), PairCache(points, lambda pa, pb: calls.append(1) or f(pa, pb), 119)
        for rows, cols in ((rng.choice(120, 30, replace=False), np.arange(120)), (np.arange(4), rng.choice(120, 9)),
                           (np.arange(0), np.arange(3))):
            ref, got, fancy = direct(rows, cols), cached(rows, cols), f(points, points)[rows][:, cols]
            assert np.array_equal(ref, got) and np.array_equal(got, fancy)
            for out in (ref, got):
                assert (out.flags.c_contiguous, out.flags.f_contiguous) == (fancy.flags.c_contiguous, fancy.flags.f_contiguous)
        assert cached.symmetric and direct.matrix is None
    assert len(calls) == 6

def test_posterior_equals_the_plain_numpy_formulation():
    """The planner's posterior (compiled gathers from the all-pairs kernel, the Gram matrix and the
    cross-covariance factorised and solved in place) against the formulation before issue 23's
    global-planner work: fancy-indexed copies, nothing overwritten.  Bit for bit."""
    from himos_planning.global_planner.node_stats import belief_layers

    grid = grid_m(30.0)
    prob = _surveyed_belief(grid, 3)
    prob[: grid.size // 3] = 0.5
    planner = GlobalPlanner(grid, P)
    planner.plan([3.0, 4.0], prob, 1500.0)              # splits the surveyed part
    ids, mu, s2 = planner.posterior(prob)
    g = planner.graph
    p, v = belief_layers(prob)
    stats = aggregate_node_stats(g, p, v)
    micro = stats.ids
    assert 0 < micro.size < ids.size
    k_all = sq_exp_kernel(g.centre, g.centre, P.gp_length_scale, P.gp_signal_variance)
    gp = train_gp(stats.points, stats.rho, stats.nu2, P.gp_length_scale, P.gp_signal_variance, P.gp_prior_mean,
                  P.gp_jitter, gram=k_all[micro][:, micro])
    mu_ref, s2_ref = gp.predict(g.centre[ids], cross=k_all[micro][:, ids])
    assert np.array_equal(ids, g.active_ids())
    assert np.array_equal(mu, mu_ref) and np.array_equal(s2, s2_ref)


def test_marking_a_reach_again_changes_nothing():
    """serve_plan merges every reached region at every call; marking a region again from the same
    point (a shortcut) leaves the same state as marking it once, also across a split."""
    grid = grid_m(12.0)
    surveyed = np.full(grid.size, 0.97)
    once, again = GlobalPlanner(grid, P_NOCAP), GlobalPlanner(grid, P_NOCAP)
    reach = [(0, np.array([0.6, 1.2])), (5, np.array([6.3, 5.1]))]
    for planner, repeat in ((once, 1), (again, 3)):
        for i, xy in reach[:1] * repeat:
            planner.mark_visited(i, xy)
        d1 = planner.plan([6.0, 6.0], surveyed, 500.0)      # splits macro 0 and 5
        for i, xy in reach * repeat:
            planner.mark_visited(i, xy)
        d2 = planner.plan([6.0, 6.0], surveyed, 400.0)
        planner.result = (d1, d2)
    assert np.array_equal(once.visited, again.visited) and once.visited[once.graph.n_macro:].sum() == 2
    assert once._reach_point.keys() == again._reach_point.keys()
    for (a, b) in zip(once.result, again.result):
        assert a.v_next_id == b.v_next_id and np.array_equal(a.route_ids, b.route_ids)
    again.mark_visited(0, np.array([3.5, 3.5]))             # another point: the full path
    assert np.array_equal(again._reach_point[0], [3.5, 3.5])


def test_op_degenerate_inputs():
    pts = np.array([[3.0, 4.0], [6.0, 8.0]])
    assert solve_op([0, 0], pts, [1.0, 1.0], 4.9).route.size == 0                # nothing in reach
    assert list(solve_op([0, 0], pts, [1.0, 1.0], 5.0).route) == [0]            # exactly on the budget
    assert list(solve_op([0, 0], pts, [1.0, 1.0], 10.0).route) == [0, 1]
    assert solve_op([0, 0], pts, [0.0, 0.0], 100.0).route.size == 0             # no reward
    with pytest.raises(ValueError):
        solve_op([0, 0], pts, [1.0, 1.0], -1.0)


# -- planner -------------------------------------------------------------------------------
def _surveyed_belief(grid: GridSpec, seed: int = 0) -> np.ndarray:
    """B^S: a confident, random patchy substrate map (every region splits)."""
    rng = np.random.default_rng(seed)
    hard = np.kron(rng.random((grid.height // 8 + 1, grid.width // 8 + 1)) < 0.4, np.ones((8, 8), bool))
    return np.where(hard[:grid.height, :grid.width].ravel(), 0.98, 0.02)


def test_directive_fields_and_t_local():
    grid = grid_m(30.0)
    planner = GlobalPlanner(grid, P, seed=3)
    pose = np.array([1.3, 2.1, 0.4])
    d = planner.plan(pose, np.full(grid.size, 0.5), 1500.0)
    assert isinstance(d, Directive) and not d.exhausted and not d.over_budget
    g = planner.graph
    assert d.v_next.shape == (2,) and np.array_equal(d.v_next, g.centre[d.v_next_id])
    assert d.v_next_level == "macro" and d.v_next_half_size == 2.0 and d.reach_radius == 2.0
    e = float(np.hypot(*(d.v_next - pose[:2])))
    assert d.t_local == pytest.approx(max(P.c * e, P.t_local_min))
    assert d.route.shape == (d.route_ids.size, 2) and d.v_next_id not in d.route_ids
    assert d.stats.d_rem == pytest.approx(1500.0 / P.c)
    assert d.stats.route_length <= d.stats.d_rem + 1e-9
    assert d.stats.n_nodes == d.stats.n_macro == g.n_macro and d.stats.n_micro == 0
    full = np.r_[d.v_next_id, d.route_ids]
    assert d.stats.route_length == pytest.approx(path_length(pose[:2], g.centre, full))
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.t_local = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        d.v_next[0] = 0.0
    # a far first node: T_local = c ||e_next|| exactly
    planner2 = GlobalPlanner(grid, P)
    for i in planner2.graph.active_ids():
        if np.hypot(*(planner2.graph.centre[i] - [28.0, 28.0])) > 4.0:
            planner2.mark_visited(int(i))
    d2 = planner2.plan([2.0, 2.0], np.full(grid.size, 0.5), 1500.0)
    e2 = float(np.hypot(*(d2.v_next - [2.0, 2.0])))
    assert e2 > 20 and d2.t_local == pytest.approx(P.c * e2)


def test_micro_nodes_after_survey_and_visited_nodes_are_never_routed():
    grid = grid_m(20.0)
    planner = GlobalPlanner(grid, P)
    prob = _surveyed_belief(grid)
    d = planner.plan([10.0, 10.0], prob, 240.0)             # D_rem = 40 m: ~20 of 100 nodes
    g = planner.graph
    assert g.split.all() and d.v_next_level == "micro" and d.stats.n_micro == g.n_micro
    assert d.v_next_half_size == 1.0 and d.reach_radius == 1.0
    # the route favours hard substrate: its share of hard regions exceeds the map's
    rho = aggregate_node_stats(g, prob, prob * (1 - prob)).rho
    hard = rho > 0.5
    on_route = np.r_[d.v_next_id, d.route_ids] - g.n_macro
    assert hard[on_route].mean() > hard.mean() + 0.15
    visited = {d.v_next_id, *d.route_ids[:5].tolist()}
    for i in visited:
        planner.mark_visited(int(i))
    d2 = planner.plan([10.0, 10.0], prob, 600.0)
    assert d2.v_next_id not in visited and not visited & set(d2.route_ids.tolist())
    assert d2.stats.n_visited == len(visited)


def test_exhausted_when_no_reward_is_left():
    grid = grid_m(8.0)                                    # 2 x 2 macro regions
    planner = GlobalPlanner(grid, P)
    for i in range(planner.graph.n_macro):
        planner.mark_visited(i)
    d = planner.plan([3.0, 3.0, 0.0], np.full(grid.size, 0.5), 500.0)
    assert d.exhausted and d.v_next_id == -1 and d.v_next_level == "none" and d.t_local == 0.0
    assert np.array_equal(d.v_next, [3.0, 3.0]) and d.route_ids.size == 0
    assert not planner.has_reached([3.0, 3.0], d)
    # new evidence splits the regions: the unvisited micro children bring reward back
    d2 = planner.plan([3.0, 3.0, 0.0], _surveyed_belief(grid), 500.0)
    assert not d2.exhausted and d2.v_next_level == "micro"


def test_budget_shorter_than_any_node_returns_nearest_over_budget():
    grid = grid_m(20.0)
    planner = GlobalPlanner(grid, P)
    pose = np.array([3.0, 3.0])                      # nearest macro centre (2, 2) at 1.41 m
    d = planner.plan(pose, np.full(grid.size, 0.5), 6.0)   # D_rem = 1 m
    assert d.over_budget and not d.exhausted and d.route_ids.size == 0
    assert np.array_equal(d.v_next, [2.0, 2.0]) and d.t_local == 6.0   # capped at T_rem
    d0 = planner.plan(pose, np.full(grid.size, 0.5), 0.0)               # T_rem = 0 is valid
    assert d0.over_budget and d0.t_local == 0.0 and np.array_equal(d0.v_next, [2.0, 2.0])
    # within budget again: not flagged
    assert not planner.plan(pose, np.full(grid.size, 0.5), 60.0).over_budget


def test_vehicle_inside_region_gets_minimum_t_local():
    grid = grid_m(4.0)                               # a map of one macro region
    planner = GlobalPlanner(grid, P)
    d = planner.plan([2.0, 2.0, 0.0], np.full(grid.size, 0.5), 1000.0)
    assert d.v_next_id == 0 and d.v_next_level == "macro" and np.array_equal(d.v_next, [2.0, 2.0])
    assert d.t_local == P.t_local_min and d.route_ids.size == 0
    assert planner.has_reached([2.0, 2.0], d)
    planner.mark_visited(d.v_next_id)
    assert planner.plan([2.0, 2.0], np.full(grid.size, 0.5), 1000.0).exhausted


def test_map_of_one_partial_macro_region():
    grid = grid_m(3.0, 2.5)                          # smaller than one macro region
    planner = GlobalPlanner(grid, P)
    g = planner.graph
    assert g.n_macro == 1 and g.n_micro == 4 and g.half_size[0] == 1.25
    d = planner.plan([0.2, 0.2], np.full(grid.size, 0.5), 100.0)
    assert d.v_next_id == 0 and np.allclose(d.v_next, [1.5, 1.25]) and d.reach_radius == 1.25
    d = planner.plan([0.2, 0.2], np.full(grid.size, 0.98), 100.0)      # surveyed: 4 micro nodes
    assert d.v_next_level == "micro" and d.stats.n_nodes == 4 and d.stats.n_macro == 0


def test_has_reached_radius_rule():
    grid = grid_m(20.0)
    planner = GlobalPlanner(grid, P)
    d = planner.plan([0.5, 0.5], np.full(grid.size, 0.5), 1000.0)
    c = d.v_next
    assert d.reach_radius == 2.0
    assert planner.has_reached(c + [1.99, 0.0], d) and planner.has_reached(c + [0.0, -2.0], d)
    assert planner.has_reached(c + [1.9, 1.9], d)               # entering the square counts (issue 15)
    assert not planner.has_reached(c + [2.01, 1.0], d) and not planner.has_reached(c + [-1.0, -2.05], d)
    assert not planner.has_reached(np.r_[c + [2.01, 0.0], 1.0], d)
    assert planner.has_reached(np.r_[c + [0.3, 0.0], 1.0], d)      # [x, y, theta] poses too
    assert planner.reach_radius(0.1) == P.reach_min_radius


def test_visited_macro_split_marks_only_the_child_reached():
    grid = grid_m(8.0)
    b_prior = np.full(grid.size, 0.5)
    surveyed = np.full(grid.size, 0.97)
    # (a) explicit reach position in the south-west quadrant of macro 0
    planner = GlobalPlanner(grid, P)
    planner.mark_visited(0, position=[0.6, 1.2])
    planner.plan([6.0, 6.0], surveyed, 500.0)
    g = planner.graph
    kids = g.children(0)
    sw = g.node_at([0.6, 1.2], "micro")
    assert planner.visited[sw] and not planner.visited[[k for k in kids if k != sw]].any()
    # (b) position taken from the last successful has_reached
    planner = GlobalPlanner(grid, P)
    d = planner.plan([0.5, 0.5], b_prior, 500.0)
    reach = d.v_next + [0.7, 0.9]
    assert planner.has_reached(reach, d)
    planner.mark_visited(d.v_next_id)
    planner.plan([6.0, 6.0], surveyed, 500.0)
    child = planner.graph.node_at(reach, "micro")
    assert planner.visited[child] and planner.visited[planner.graph.children(d.v_next_id)].sum() == 1
    # (c) no reach point known (e.g. restart): the listed ids are taken literally
    planner = GlobalPlanner(grid, P)
    planner.plan([6.0, 6.0], surveyed, 500.0, visited_ids=[0, int(kids[1])])
    assert planner.visited[0] and list(np.flatnonzero(planner.visited[kids])) == [1]
    # (d) a macro reached after it split already: the child containing the point
    planner.mark_visited(1, position=[5.0, 1.0])
    assert planner.visited[planner.graph.node_at([5.0, 1.0], "micro")]


def test_visited_ids_are_merged():
    grid = grid_m(12.0)
    planner = GlobalPlanner(grid, P)
    planner.mark_visited(8)
    d = planner.plan([1.0, 1.0], np.full(grid.size, 0.5), 800.0, visited_ids=[0, 1, np.int64(2)])
    assert set(planner.visited_ids().tolist()) == {0, 1, 2, 8} and d.stats.n_visited == 4
    assert not {0, 1, 2, 8} & set(np.r_[d.v_next_id, d.route_ids].tolist())
    with pytest.raises(ValueError):
        planner.plan([1.0, 1.0], np.full(grid.size, 0.5), 800.0, visited_ids=[10_000])


@pytest.mark.parametrize("t_rem", [-1.0, float("nan"), float("inf"), "soon"])
def test_invalid_time_raises_one_line(t_rem):
    grid = grid_m(8.0)
    with pytest.raises(ValueError) as err:
        GlobalPlanner(grid, P).plan([1.0, 1.0], np.full(grid.size, 0.5), t_rem)
    assert "\n" not in str(err.value) and "t_remaining" in str(err.value)


@pytest.mark.parametrize("pose", [[float("nan"), 1.0, 0.0], [1.0, float("inf")], [1.0, 2.0, float("nan")], [1.0]])
def test_invalid_pose_raises_one_line(pose):
    grid = grid_m(8.0)
    with pytest.raises(ValueError) as err:
        GlobalPlanner(grid, P).plan(pose, np.full(grid.size, 0.5), 100.0)
    assert "\n" not in str(err.value) and "pose" in str(err.value)


def test_same_seed_same_directive():
    grid = grid_m(30.0)
    rng = np.random.default_rng(9)
    prob = _surveyed_belief(grid, 1)
    prob[grid.size // 2:] = 0.5                       # half surveyed: macro and micro nodes
    prob = np.clip(prob + rng.normal(0, 0.01, prob.size), 0, 1)

    def run(seed):
        planner = GlobalPlanner(grid, P_NOCAP, seed=seed)
        out = []
        for k, pose in enumerate(([3.0, 4.0], [15.0, 20.0], [27.0, 3.0])):
            d = planner.plan(pose, prob, 1800.0 - 300 * k)
            planner.mark_visited(d.v_next_id, position=d.v_next)
            out.append(d)
        return out

    a, b = run(4), run(4)
    for x, y in zip(a, b):
        assert x.v_next_id == y.v_next_id and x.t_local == y.t_local
        assert np.array_equal(x.route_ids, y.route_ids) and np.array_equal(x.route, y.route)
        assert x.stats.route_reward == y.stats.route_reward and x.stats.iterations == y.stats.iterations
    # a call is a function of its inputs and the planner state: repeating it gives the same answer
    planner = GlobalPlanner(grid, P_NOCAP, seed=4)
    d1 = planner.plan([3.0, 4.0], prob, 1800.0)
    d2 = planner.plan([3.0, 4.0], prob, 1800.0)
    assert d1.v_next_id == d2.v_next_id and np.array_equal(d1.route_ids, d2.route_ids)


def test_plan_accepts_a_real_belief():
    grid = grid_m(16.0)
    params = load_params()
    belief = Belief(grid, params.belief, fls_model(params), flc_model(params))
    planner = GlobalPlanner(grid, params, seed=0)          # Params without the block: defaults
    assert planner.params == GlobalPlannerParams()
    d = planner.plan(np.array([8.0, 8.0, 0.0]), belief, 2000.0)
    assert not d.exhausted and d.stats.n_micro == 0
    belief.l_s[:] = 5.0                                      # confidently hard everywhere
    d = planner.plan(np.array([8.0, 8.0, 0.0]), belief, 2000.0)
    assert d.stats.n_macro == 0 and d.stats.n_micro == planner.graph.n_micro


def test_grid_resolution_must_fit_the_regions():
    with pytest.raises(ValueError):
        GlobalPlanner(GridSpec(width=10, height=10, resolution=0.3), P)


# -- parameters ------------------------------------------------------------------------------
def test_shared_parameter_file_block_loads_to_the_defaults():
    from himos_core.params import default_params_path

    data = yaml.safe_load(default_params_path().read_text())
    assert load_params().global_planner == GlobalPlannerParams()
    assert set(data["global_planner"]) == {f.name for f in dataclasses.fields(GlobalPlannerParams)}
    assert global_params_from_dict(data) == GlobalPlannerParams()
    assert global_params_from_dict(data["global_planner"]) == GlobalPlannerParams()
    p = GlobalPlannerParams()
    assert (p.macro_size, p.micro_size, p.c, p.beta) == (4.0, 2.0, 6.0, 0.6)       # Tab. I


def test_planner_takes_params_in_every_form():
    grid = grid_m(8.0)

    @dataclasses.dataclass(frozen=True)
    class Mirror:                         # the block mirrored as a himos_sim dataclass after the merge
        beta: float = 0.3
        c: float = 5.0

    @dataclasses.dataclass(frozen=True)
    class Shared:
        global_planner: Mirror = Mirror()

    assert GlobalPlanner(grid, Shared()).params == dataclasses.replace(P, beta=0.3, c=5.0)
    assert GlobalPlanner(grid, {"global_planner": {"beta": 0.2}}).params.beta == 0.2
    assert GlobalPlanner(grid, None).params == P
    with pytest.raises(ParamError):
        GlobalPlanner(grid, {"beta": -1.0})
    with pytest.raises(TypeError):
        GlobalPlanner(grid, 3.0)
    with pytest.raises(ValueError):
        GlobalPlanner(grid, P, seed=-1)


@pytest.mark.parametrize("bad,needle", [
    ({"beta": -0.1}, "global_planner.beta"),
    ({"c": 0}, "global_planner.c"),
    ({"c": float("nan")}, "global_planner.c"),
    ({"split_threshold": 0.3}, "global_planner.split_threshold"),
    ({"macro_size": 6.0}, "global_planner.macro_size"),
    ({"gp_prior_mean": 1.5}, "global_planner.gp_prior_mean"),
    ({"ils_patience": 0}, "global_planner.ils_patience"),
    ({"ils_max_iterations": 2.5}, "global_planner.ils_max_iterations"),
    ({"seed": True}, "global_planner.seed"),
    ({"beta": "high"}, "global_planner.beta"),
    ({"betta": 0.6}, "global_planner.betta"),
])
def test_bad_params_raise_one_line(bad, needle):
    with pytest.raises(ParamError) as err:
        global_params_from_dict(bad)
    assert needle in str(err.value) and "\n" not in str(err.value)
