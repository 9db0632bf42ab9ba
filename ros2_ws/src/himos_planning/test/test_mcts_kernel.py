"""The compiled MCTS kernel (baselines/mcts_kernel.py) against its numpy reference (mcts_numpy.py).

Each step of the kernel is fed the same random inputs and the same random stream as the
reference: sampled outcomes and window updates must be bit-equal, rewards equal to 1e-12
relative, and both generators must end in the same state (the same number of draws).  Then a
whole mission: the kernel's sequential UCT takes the reference's decisions, action for action.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.planner_api import MissionContext
from himos_core.sensors import flc_model, fls_model
from himos_core.world.catalogue import suite_map_path, suite_start_poses
from himos_core.world.grid import GridSpec, SeabedWorld
from himos_core.world.map_io import load_map
from himos_planning.baselines import mcts_kernel as K
from himos_planning.baselines.mcts import MctsPlanner
from himos_planning.baselines.mcts_numpy import _Node
from himos_planning.baselines.mcts_tables import _F
from himos_planning.belief import Belief
from himos_sim.runner.mission import run_mission

PARAMS = load_params()


def _state(rng) -> dict:
    return rng.bit_generator.state


def _random_case(seed: int):
    """A planner with its window cut from a random belief at a random pose of a random reef."""
    rng = np.random.default_rng(seed)
    grid = GridSpec(120, 120, 0.25)
    s = rng.random(grid.shape) < 0.5
    world = SeabedWorld(grid, s, s & (rng.random(grid.shape) < 0.1), name="rand")
    belief = Belief(world.grid, PARAMS.belief, fls_model(PARAMS), flc_model(PARAMS))
    lo, hi = PARAMS.belief.l_min, PARAMS.belief.l_max
    belief.l_s[:] = rng.uniform(lo, hi, grid.size)
    belief.l_c[:] = rng.uniform(lo, hi, grid.size)
    belief.dlc_covered[:] = rng.random(grid.size) < 0.2
    # near a corner half the time: dead cells outside the map inside the window
    pose = (rng.uniform(0.3, 29.7), rng.uniform(0.3, 29.7), rng.uniform(-4.0, 4.0))
    planner = MctsPlanner()
    planner.reset(MissionContext(grid, PARAMS, np.asarray(pose), 100.0, 0))
    planner._window(pose, belief)
    return planner, pose, rng


def test_log_array_equals_numpy_log():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(1e-6, 1.0, 4000), 1.0 - rng.uniform(0.0, 1e-3, 1000),
                        2.0 ** -np.arange(0, 30, dtype=float), rng.uniform(1.0, 1e3, 1000)])
    out = np.empty_like(x)
    K.log_array(x, out, x.size, np.empty_like(x), np.empty_like(x))
    ref = np.log(x)
    assert np.all(np.abs(out - ref) <= 1e-15 * np.maximum(np.abs(ref), 1e-3))
    assert out[5000] == 0.0                    # ln 1 exactly


@pytest.mark.parametrize("seed", range(12))
def test_one_simulated_sensing_step_equals_the_reference(seed):
    """FLS, FLC and DLC at one pose: reward, every window value and the random stream."""
    p, pose, rng = _random_case(seed)
    # a pose inside the window's sensing range: the vehicle cell +- depth steps of 0.25 m
    x = pose[0] + rng.uniform(-2.5, 2.5)
    y = pose[1] + rng.uniform(-2.5, 2.5)
    th = rng.uniform(-7.0, 7.0)
    tab, base, dtab = p._geom(np.array([x]), np.array([y]), np.array([th]))
    dlc = np.minimum(base[:, None] + p.dlc_tab[dtab], p.sink)
    if seed % 2:                                # a tree node's exact footprint instead
        tab_e, base_e, dlc_e = p._geom_exact((x, y, th))
        tab, base, dlc = np.array([tab_e]), np.array([base_e]), dlc_e[None, :]
    es, ec, cov = p._w_es[None].copy(), p._w_ec[None].copy(), p._w_cov[None].copy()
    r_ref = np.random.default_rng([seed, 7])
    reward_ref = p._sense(tab, base, dlc, es, ec, cov, r_ref)[0]

    kes, kec, kcov = p._w_es.copy(), p._w_ec.copy(), p._w_cov.copy()
    r_k = np.random.default_rng([seed, 7])
    buf = p._k_buf
    kinv = _F(p._kinv)
    row = int(tab[0])
    f, c = p._k_fls, p._k_flc
    reward = 0.0
    reward += p.w_fls * K.sector_update(r_k, row, int(base[0]), f[0], f[1][row], *f[2:], kes, kec, p._w_alive,
                                        p.sink, kinv, True, p._es_lo, p._es_hi, p.w_fls != 0.0, buf)
    reward += p.w_flc * K.sector_update(r_k, row, int(base[0]), c[0], c[1][row], *c[2:], kes, kec, p._w_alive,
                                        p.sink, kinv, False, p._ec_lo, p._ec_hi, p.w_flc != 0.0, buf)
    reward += K.dlc_update(r_k, dlc[0].astype(np.int64), kes, kec, kcov, p.sink, kinv, p._es_lo, p._ec_lo, p._ec_hi)

    assert reward > 0.0
    assert reward == pytest.approx(reward_ref, rel=1e-12, abs=0.0)
    live = slice(0, p.sink)                     # the sink cell is scratch (the kernel never writes it)
    assert np.array_equal(kes[live], es[0, live]) and np.array_equal(kec[live], ec[0, live])
    assert np.array_equal(kcov[live], cov[0, live])
    assert (kes[live] != p._w_es[live]).sum() > 100          # the step changed the window
    assert _state(r_k) == _state(r_ref)


@pytest.mark.parametrize("seed", range(8))
def test_select_rollout_and_tree_nodes_equal_the_reference(seed):
    p, pose, rng = _random_case(100 + seed)
    dt, ext, acts = float(p.dt), p._k_ext, p._k_actions
    # tree nodes: admissible actions and exact geometry, also right at the map's edge
    tree = K.new_tree(64, p._dlc_off.size)
    for k in range(20):
        x, y, th = (pose[0] + rng.uniform(-2.0, 2.0), pose[1] + rng.uniform(-2.0, 2.0), rng.uniform(-7.0, 7.0))
        x, y = min(max(x, 0.01), 29.99), min(max(y, 0.01), 29.99)
        i = K.add_node(tree, x, y, th, acts, dt, ext, p._k_geo(), *p._k_dlc_geo)
        tab, base, dlc = p._geom_exact((x, y, th))
        assert (tree[K.TAB][i], tree[K.BASE][i]) == (tab, base)
        assert np.array_equal(tree[K.DLC][i], dlc)
        assert np.flatnonzero(tree[K.VALID][i]).tolist() == p._valid((x, y, th))
        assert K.next_pose(x, y, th, acts, k % 9, dt) == p._next_pose((x, y, th), k % 9)
    # UCB1 selection on random statistics, some actions untried
    for k in range(20):
        node = _Node((0.0, 0.0, 0.0), sorted(rng.choice(9, size=rng.integers(1, 10), replace=False).tolist()),
                     (0, 0, None))
        for a in node.valid:
            node.n[a] = float(rng.integers(0, 5) if k % 2 else rng.integers(1, 30))
            node.w[a] = node.n[a] * rng.uniform(0.0, 3.0)
        node.visits = int(sum(node.n)) + 1
        tree[K.VALID][0] = False
        tree[K.VALID][0, node.valid] = True
        tree[K.N][0], tree[K.W][0], tree[K.VISITS][0] = node.n, node.w, node.visits
        r_ref, r_k = np.random.default_rng([seed, k]), np.random.default_rng([seed, k])
        assert K.select(tree, 0, p.c_uct, r_k) == p._select(node, r_ref)
        assert _state(r_k) == _state(r_ref)
    # the rollout policy, from poses near the edge too (its replacement draws)
    for k in range(40):
        x, y, th = rng.uniform(0.02, 29.98), rng.uniform(0.02, 29.98), rng.uniform(-7.0, 7.0)
        r_ref, r_k = np.random.default_rng([seed, 50 + k]), np.random.default_rng([seed, 50 + k])
        ref = p._rollout(np.array([x]), np.array([y]), np.array([th]), r_ref)
        got = K.rollout_step(x, y, th, acts, dt, ext, p.p_forward, r_k)
        assert np.allclose(got, [v[0] for v in ref], rtol=0.0, atol=1e-12)
        assert _state(r_k) == _state(r_ref)


def test_a_decision_equals_the_reference_and_batches_stay_in_the_tree():
    p, pose, rng = _random_case(7)
    p.batch = 1
    picks = []
    for kernel in ("numba", "numpy"):
        r = np.random.default_rng([3, 1])
        if kernel == "numba":
            picks.append(p._decide_kernel(pose, r, 0.0, n_sims=200))
        else:
            p.sims = 200
            a, root, done = p.decide_numpy(pose, r)
            picks.append((a, done))
            ref_n = [root.n[a] for a in range(9)]
    assert picks[0] == picks[1]
    assert p._tree[K.N][0].tolist() == ref_n                      # every root visit count
    # batched (virtual loss): the visits still sum to the simulations, within the node pool
    p.kernel, p.batch = "numba", 20
    a, done = p._decide_kernel(pose, np.random.default_rng(0), 0.0, n_sims=200)
    assert done == 200 and p._tree[K.N][0].sum() == 200 and p._tree[K.COUNT][0] <= 201


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_sequential_uct_takes_the_reference_decisions_over_a_whole_minute():
    """60 s (120 decisions) on a paper tuning reef, sequential UCT: the kernel and the numpy
    reference fly the same mission, action for action (sims reduced to keep the test short;
    ``benchmarks/bench_mcts.py --check-reference`` does the same at 600)."""
    name = "paper_tune_hard_02"
    world = load_map(suite_map_path(name))
    start = np.array(suite_start_poses(name)[1])
    runs = {}
    for kernel in ("numba", "numpy"):
        planner = MctsPlanner(sims=40, batch=1, kernel=kernel)
        res = run_mission(world, planner, start, 60.0, 11, PARAMS)
        runs[kernel] = res
    a, b = runs["numba"], runs["numpy"]
    assert len(a.trajectory) == 121
    assert a.trajectory == b.trajectory and a.timeline == b.timeline
    moved = np.hypot(*(np.array(a.trajectory[-1][1:3]) - start[:2]))
    assert moved > 3.0 and not math.isclose(a.trajectory[-1][3], start[2])
