"""Log-odds belief (Eq. 3), saturation, DLC, the s/c coupling, and OccupancyGrid values."""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.sensors import flc_model, fls_model
from himos_core.world.grid import GridSpec
from himos_planning.belief import Belief, occupancy_values

PARAMS = load_params()
GRID = GridSpec(width=10, height=10, resolution=0.25)


def _belief() -> Belief:
    return Belief(GRID, PARAMS.belief, fls_model(PARAMS), flc_model(PARAMS))


def test_fls_update_against_hand_computed_values():
    b = _belief()
    # FLS at d = 3 m: P_TP = 0.95, P_FP = 0.05 -> +/- log(19) per observation.
    b.update_fls(np.array([0, 1]), np.array([1, 0], dtype=np.uint8), np.array([3.0, 3.0], dtype=np.float32))
    assert b.l_s[0] == pytest.approx(math.log(19), rel=1e-6)
    assert b.l_s[1] == pytest.approx(-math.log(19), rel=1e-6)
    # FLC at d = 1.25 m: P_TP = 0.925, P_FP = 0.075; a miss: log(0.075 / 0.925).
    b.update_flc(np.array([2]), np.array([0], dtype=np.uint8), np.array([1.25], dtype=np.float32))
    assert b.l_c[2] == pytest.approx(math.log(0.075 / 0.925), rel=1e-6)
    # Untouched cells keep the prior 0.5.
    assert b.l_s[5] == 0.0 and b.l_c[5] == 0.0
    # Two hits then a miss at the same distance sum.
    b.update_fls(np.array([3]), np.array([1], dtype=np.uint8), np.array([3.0], dtype=np.float32))
    b.update_fls(np.array([3]), np.array([1], dtype=np.uint8), np.array([3.0], dtype=np.float32))
    b.update_fls(np.array([3]), np.array([0], dtype=np.uint8), np.array([3.0], dtype=np.float32))
    assert b.l_s[3] == pytest.approx(math.log(19), rel=1e-6)


def test_saturation():
    b = _belief()
    for _ in range(20):
        b.update_fls(np.array([0, 1]), np.array([1, 0], dtype=np.uint8), np.array([0.2, 0.2], dtype=np.float32))
    assert b.l_s[0] == pytest.approx(PARAMS.belief.l_max) and b.l_s[1] == pytest.approx(PARAMS.belief.l_min)
    # Saturated evidence is still revisable by contrary observations.
    b.update_fls(np.array([0]), np.array([0], dtype=np.uint8), np.array([3.0], dtype=np.float32))
    assert b.l_s[0] == pytest.approx(PARAMS.belief.l_max - math.log(19), rel=1e-5)


def test_dlc_sets_cells_deterministically_and_marks_history():
    b = _belief()
    b.update_dlc(np.array([4, 5]), np.array([1, 0], dtype=np.uint8))
    assert b.l_c[4] == pytest.approx(PARAMS.belief.l_max) and b.l_s[4] == pytest.approx(PARAMS.belief.l_max)
    assert b.l_c[5] == pytest.approx(PARAMS.belief.l_min) and b.l_s[5] == 0.0
    assert b.dlc_covered[[4, 5]].all() and b.dlc_covered.sum() == 2
    assert b.target_prob()[4] > 0.99 and b.target_prob()[5] < 0.01


def test_coupling_equals_enumeration_of_the_joint():
    """P(c=1|s=0)=0: compare with brute-force Bayes over the states (s, c) in {00, 10, 11}."""
    rng = np.random.default_rng(0)
    fls, flc = fls_model(PARAMS), flc_model(PARAMS)
    pi = PARAMS.belief.prior
    for _ in range(30):
        b = _belief()
        # At most two observations each, far enough that the log-odds stay below saturation.
        zs = rng.integers(0, 2, size=rng.integers(0, 3))
        zc = rng.integers(0, 2, size=rng.integers(0, 3))
        ds = rng.uniform(2.0, 6.0, size=zs.size).astype(np.float32)
        dc = rng.uniform(1.0, 2.5, size=zc.size).astype(np.float32)
        for z, d in zip(zs, ds):
            b.update_fls(np.array([0]), np.array([z], dtype=np.uint8), np.array([d]))
        for z, d in zip(zc, dc):
            b.update_flc(np.array([0]), np.array([z], dtype=np.uint8), np.array([d]))
        post = {}
        for s, c in [(0, 0), (1, 0), (1, 1)]:
            prior = (1 - PARAMS.belief.prior) if s == 0 else PARAMS.belief.prior * (pi if c else 1 - pi)
            lik = 1.0
            for z, d in zip(zs, ds.astype(float)):
                p1 = fls.p_tp(d) if s else fls.p_fp(d)
                lik *= p1 if z else 1 - p1
            for z, d in zip(zc, dc.astype(float)):
                p1 = flc.p_tp(d) if c else flc.p_fp(d)
                lik *= p1 if z else 1 - p1
            post[(s, c)] = prior * lik
        norm = sum(post.values())
        assert b.substrate_prob()[0] == pytest.approx((post[(1, 0)] + post[(1, 1)]) / norm, rel=1e-5)
        assert b.target_prob()[0] == pytest.approx(post[(1, 1)] / norm, rel=1e-5)


def test_prior_and_variance():
    b = _belief()
    assert np.allclose(b.substrate_prob(), 0.5) and np.allclose(b.target_prob(), 0.25)
    assert np.allclose(b.substrate_variance(), 0.25)
    b.update_fls(np.array([0]), np.array([1], dtype=np.uint8), np.array([3.0], dtype=np.float32))
    assert b.substrate_variance()[0] == pytest.approx(0.95 * 0.05, rel=1e-5)


def test_occupancy_values():
    v = occupancy_values(np.array([0.0, 0.004, 0.5, 0.996, 1.0, np.nan, 1.2, -0.1]))
    assert v.dtype == np.int8
    assert v.tolist() == [0, 0, 50, 100, 100, -1, 100, 0]


def test_copy_is_independent():
    b = _belief()
    c = b.copy()
    c.update_dlc(np.array([1]), np.array([1], dtype=np.uint8))
    assert b.l_c[1] == 0.0 and not b.dlc_covered[1]


def test_target_logodds_is_the_logit_of_target_prob():
    b = _belief()
    rng = np.random.default_rng(4)
    b.l_s[:] = rng.uniform(PARAMS.belief.l_min, PARAMS.belief.l_max, b.l_s.size).astype(np.float32)
    b.l_c[:] = rng.uniform(PARAMS.belief.l_min, PARAMS.belief.l_max, b.l_c.size).astype(np.float32)
    p = b.target_prob()
    assert np.allclose(b.target_logodds(), np.log(p) - np.log1p(-p), rtol=1e-9, atol=1e-9)


def test_flc_lambda0_is_low_only_where_the_candidate_belief_is_uncertain():
    """Sec. V-B / V-D: Lambda_0^FLC = |logit P(c=1)|, the belief the candidate map thresholds;
    sand the FLS has confirmed is known to the FLC too, although l^C (given s = 1) is still 0."""
    from himos_planning.local_planner.belief_dynamics import snapshot

    b = _belief()
    sand = np.arange(GRID.size) < GRID.size // 2
    b.l_s[sand] = PARAMS.belief.l_min            # confirmed sand, never seen by the FLC
    snap = snapshot(b, PARAMS.local_planner.delta, pool_factor=1)
    assert np.all(np.abs(b.l_c[sand]) == 0.0)  # the conditional belief alone would call it unknown
    assert snap.lam0_flc[sand].min() > 6.0     # P(c=1) < 0.0025
    assert snap.lam0_flc[~sand].max() == pytest.approx(abs(math.log(0.25 / 0.75)), rel=1e-6)
