"""HIMoS+ (issue 36): the reward of what is left to find, the empirical GP prior, kept timeouts,
and the planner that flies them; ``himos`` stays the paper's."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from himos_core.params import ParamError, load_params
from himos_core.planner_api import Directive, MissionContext, PlanStats
from himos_core.sensors import flc_model, fls_model
from himos_core.world.grid import GridSpec, SeabedWorld
from himos_planning.belief import Belief
from himos_planning.global_planner import GlobalPlanner
from himos_planning.global_planner.graph import MultiResolutionGraph
from himos_planning.global_planner.unsampled import (empirical_prior_mean, gathered_share, target_rate,
                                                    unsampled_reward)
from himos_planning.hierarchy import HimosPlanner, HimosPlus
from himos_planning.planners import make_planner

P = load_params()
GRID = GridSpec(80, 80, 0.25)                   # 20 m: 5 x 5 macro regions of 4 m (16 x 16 cells)


def _belief() -> Belief:
    return Belief(GRID, P.belief, fls_model(P), flc_model(P))


def _cells(x0, x1, y0, y1) -> np.ndarray:
    """Flat indices of the cells whose centres lie in [x0, x1) x [y0, y1) m."""
    xs = (np.arange(GRID.width) + 0.5) * GRID.resolution
    ys = (np.arange(GRID.height) + 0.5) * GRID.resolution
    cols = np.flatnonzero((xs >= x0) & (xs < x1))
    rows = np.flatnonzero((ys >= y0) & (ys < y1))
    return (rows[:, None] * GRID.width + cols[None, :]).ravel()


def test_target_rate_starts_at_the_prior_and_follows_what_the_flc_saw():
    s = np.array([1.0, 1.0, 1.0, 0.0, 0.5])
    c = np.array([0.1, 0.1, 0.1, 0.9, 0.5])
    seen = np.array([True, True, True, True, False])
    # (1*0.1 * 3 + 0 + prior 0.5 x 1 pseudo-cell) / (3 + 0 + 1)
    assert target_rate(s, c, seen, 0.5) == pytest.approx((0.3 + 0.5) / 4.0)
    assert target_rate(s, c, np.zeros(5, bool), 0.5) == pytest.approx(0.5)


def test_a_sampled_out_patch_is_worth_nothing_and_unexplored_ground_its_base_rate():
    g = MultiResolutionGraph(GRID, 4.0, 2.0, 0.1)
    g.force_split(np.arange(g.n_macro))
    b = _belief()
    hi, lo = P.belief.l_max, P.belief.l_min
    patch, rich, plain = _cells(0, 2, 0, 2), _cells(4, 6, 0, 2), _cells(8, 10, 0, 2)
    for cells in (patch, rich, plain):
        b.l_s[cells] = hi                               # hard substrate, seen by the FLS
    b.l_c[patch] = hi                                   # coral everywhere ...
    b.dlc_covered[patch] = True                         # ... all of it under the DLC: sampled out
    b.l_c[rich[:8]] = hi                                # 8 confident targets, not yet sampled
    b.l_c[rich[8:]] = lo
    substrate = b.substrate_prob().astype(np.float64).ravel()
    ids = np.array([g.node_at(np.array(p), "micro") for p in ((1, 1), (5, 1), (9, 1), (15, 15))])
    mu, s2 = np.ones(4), np.zeros(4)
    r, kappa = unsampled_reward(g, ids, mu, s2, np.zeros(4, bool), b, substrate, beta=0.6)
    bs, bc = substrate, 0.5 * (1 + np.tanh(0.5 * b.l_c.astype(np.float64)))
    assert r[0] == 0.0                                  # sampled out: no pull at all
    assert r[1] == pytest.approx(float(np.sum(bs[rich] * bc[rich])))      # the belief's own P(c = 1 | z)
    assert 7.9 < r[1] < 8.1
    # the plain patch's cells are unseen by the FLC: B^S x kappa each; the far corner's at its B^S too
    assert r[2] == pytest.approx(kappa * float(bs[plain].sum()))
    seen = np.concatenate([patch, rich])               # every cell whose l^C moved off the prior
    assert kappa == pytest.approx((float(np.sum(bs[seen] * bc[seen])) + 0.5) / (float(bs[seen].sum()) + 1.0))
    assert r[3] == pytest.approx(kappa * float(bs[_cells(14, 16, 14, 16)].sum()))
    # visited regions stay at zero, and the UCB term is sigma x kappa x the open cells
    r2, _ = unsampled_reward(g, ids, mu, np.full(4, 0.04), np.array([0, 0, 0, 1], bool), b, substrate, beta=0.6)
    assert r2[3] == 0.0 and r2[2] == pytest.approx(r[2] + 0.6 * 0.2 * kappa * 64)
    with pytest.raises(ValueError, match="needs the belief's coral layer"):
        unsampled_reward(g, ids, mu, s2, np.zeros(4, bool), substrate, substrate, beta=0.6)


def test_the_empirical_prior_mean_and_the_gathered_share():
    assert empirical_prior_mean(np.array([0.2, 0.6, 1.3]), 0.0) == pytest.approx(0.7)
    assert empirical_prior_mean(np.zeros(0), 0.25) == 0.25
    g = MultiResolutionGraph(GRID, 4.0, 2.0, 0.1)
    b = _belief()
    b.dlc_covered[_cells(0, 2, 0, 1)] = True            # half of micro region (0..2, 0..2)
    g.force_split(np.array([0]))
    micro = g.node_at(np.array([1.0, 1.0]), "micro")
    macro = g.node_at(np.array([5.0, 1.0]), "macro")
    share = gathered_share(g, np.array([micro, macro]), b)
    assert share.tolist() == [0.5, 0.0]


def test_the_global_planner_leaves_a_sampled_out_patch_for_unexplored_ground():
    """The demo's collapse in miniature: beside the vehicle an explored hard patch whose targets are
    all sampled, across the map unexplored ground.  Eq. (5) sends the vehicle to the patch (its mu
    is high); 'unsampled' sends it away."""
    b = _belief()
    near = _cells(0, 12, 0, 12)
    b.l_s[near] = P.belief.l_max
    b.l_c[near] = P.belief.l_max
    b.dlc_covered[near] = True
    pose = np.array([6.0, 6.0, 0.0])
    dirs = {}
    for mode in ("paper", "unsampled"):
        params = dataclasses.replace(P, global_planner=dataclasses.replace(P.global_planner, reward_mode=mode))
        d = GlobalPlanner(GRID, params).plan(pose, b, 600.0)
        dirs[mode] = d
    assert max(dirs["paper"].v_next) < 12.0                            # into the sampled-out patch
    assert max(dirs["unsampled"].v_next) > 12.0                        # out of it
    assert dirs["unsampled"].v_next_level == "macro"


def test_himos_plus_applies_its_section_and_himos_stays_the_papers():
    plus = HimosPlus.plus_params(P)
    hp = P.himos_plus
    assert (plus.global_planner.reward_mode, plus.global_planner.gp_prior_mode, plus.global_planner.t_local_mode,
            plus.global_planner.timeout_mode) == (hp.reward_mode, hp.gp_prior_mode, hp.t_local_mode, hp.timeout_mode)
    fixed = HimosPlus.plus_params(dataclasses.replace(P, himos_plus=dataclasses.replace(hp, h_fixed=8)))
    assert fixed.local_planner.h_min == fixed.local_planner.h_max == 8
    assert (plus.local_planner.h_min, plus.local_planner.h_max) == (
        (hp.h_fixed, hp.h_fixed) if hp.h_fixed else (P.local_planner.h_min, P.local_planner.h_max))
    assert (P.global_planner.reward_mode, P.global_planner.gp_prior_mode, P.global_planner.timeout_mode,
            P.global_planner.t_local_mode) == ("paper", "fixed", "drop", "paper")
    assert make_planner("himos_plus").name == "himos_plus" and type(make_planner("himos")) is HimosPlanner
    adaptive = HimosPlus.plus_params(dataclasses.replace(P, himos_plus=dataclasses.replace(hp, h_fixed=0)))
    assert adaptive.local_planner == P.local_planner
    for key, bad in (("reward_mode", "greedy"), ("h_fixed", -1), ("timeout_mode", "forever")):
        with pytest.raises(ParamError, match=f"himos_plus.{key} must be"):
            dataclasses.replace(hp, **{key: bad}).check()
    with pytest.raises(ParamError, match="global_planner.reward_mode must be one of"):
        dataclasses.replace(P.global_planner, reward_mode="greedy").check()


def _timeout_directive(node: int) -> Directive:
    return Directive.to_region(P.global_planner, np.array([18.0, 18.0]), node, "micro", 1.0, 5.0,
                               np.zeros((0, 2)), np.zeros(0, int), PlanStats.unsolved())


@pytest.mark.parametrize("mode,visits", [("drop", [1, 2]), ("keep", [0, 1])])
def test_a_timed_out_region_is_dropped_or_kept_once(mode, visits):
    params = dataclasses.replace(P, global_planner=dataclasses.replace(P.global_planner, timeout_mode=mode))
    world = SeabedWorld(GRID, np.zeros(GRID.shape, bool), np.zeros(GRID.shape, bool), name="flat")
    planner = HimosPlanner()
    planner.reset(MissionContext(GRID, params, np.array([2.0, 2.0, 0.0]), 100.0, 0, truth=world))
    got = []
    for k in range(2):
        planner.directive, planner.t_directive, planner.t_next_global = _timeout_directive(7), 10.0 * k, math.inf
        assert planner._needs_global(10.0 * k + 5.0, np.array([2.0, 2.0, 0.0]))
        got.append(len([v for v, _ in planner.visits if v == 7]))
    assert got == visits and planner.local_timeouts == 2


@pytest.mark.slow
def test_a_himos_plus_mission_repeats_from_its_seed():
    from himos_core.world.catalogue import suite_map_path, suite_start_poses
    from himos_core.world.map_io import load_map
    from himos_sim.runner.mission import run_mission

    world = load_map(suite_map_path("paper_tune_hard_01"))
    start = np.array(suite_start_poses("paper_tune_hard_01")[0])
    runs = [run_mission(world, make_planner("himos_plus"), start, 40.0, 3, P) for _ in range(2)]
    assert runs[0].trajectory == runs[1].trajectory and runs[0].directives == runs[1].directives
    assert runs[0].planner == "himos_plus" and len(runs[0].directives) >= 2
    assert not math.isclose(runs[0].trajectory[-1][1], start[0])
