"""Local planner (Sec. V): proxies, belief dynamics, derivatives, NLP feasibility, toy behaviours."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.sensors import SectorFov, SquareFootprint, flc_model, fls_model
from himos_core.world.grid import GridSpec
from himos_planning.belief import Belief
from himos_planning.local_planner.belief_dynamics import h_proxy, p_samp, pool_mean, snapshot
from himos_planning.local_planner.objective import DERIV_THRESHOLD, InfoObjective, _pairs as objective_pairs
from himos_planning.local_planner.planner import FALLBACK_STRAIGHT, LocalPlanner
from himos_planning.local_planner.soft_fov import (HESS_INDEX, Jet, dlc_alpha, geometry, linear_eta, scout_jet,
                                                   sector_alpha)
from himos_planning.local_planner.warm_starts import clip_plan, rollout, straight_line

P = load_params()
LP = P.local_planner
# Behaviour tests must not depend on the machine's speed: the wall-time cap never binds here.
P_DET = dataclasses.replace(P, local_planner=dataclasses.replace(LP, max_wall_time=60.0))


# -- soft sensor fields (Sec. V-C) ---------------------------------------------------------------
def _pairs(pose, cells):
    cells = np.atleast_2d(np.asarray(cells, dtype=float))
    return np.repeat(np.atleast_2d(pose), len(cells), axis=0), cells


@pytest.mark.parametrize("sensor", ["fls", "flc"])
@pytest.mark.parametrize("heading", [0.0, 1.1, -2.5])
def test_sector_proxy_matches_the_hard_fov(sensor, heading):
    s = getattr(P.sensors, sensor)
    grid = GridSpec(120, 120, 0.25)
    pose = np.array([15.0, 15.0, heading])
    fov = SectorFov(grid, s.range, s.half_fov)
    inside, _ = fov.cells(pose)
    rows, cols = np.mgrid[0:120, 0:120]
    cx, cy = grid.centre_of(rows.ravel(), cols.ravel())
    cells = np.stack([cx, cy], axis=1)
    poses, cells = _pairs(pose, cells)
    alpha = sector_alpha(geometry(poses, cells, derivatives=False), s.range, s.half_fov,
                         LP.gamma_d, LP.gamma_a).val
    hard = np.zeros(grid.size, dtype=bool)
    hard[inside] = True
    d = np.hypot(cells[:, 0] - 15.0, cells[:, 1] - 15.0)
    bearing = np.abs((np.arctan2(cells[:, 1] - 15.0, cells[:, 0] - 15.0) - heading + np.pi) % (2 * np.pi) - np.pi)
    # Away from the boundary band (0.5 m in range, 8 deg in bearing) the proxy agrees with the hard FOV.
    clear = (np.abs(d - s.range) > 0.5) & (np.abs(bearing - s.half_fov) > math.radians(8)) & (d > 0.5)
    assert np.all(alpha[clear & hard] > 0.5)
    assert np.all(alpha[clear & ~hard] < 0.5)


def test_proxies_have_gradient_in_the_boundary_band():
    pose = np.array([0.0, 0.0, 0.0])
    s = P.sensors.fls
    cells = np.array([[s.range + 0.1, 0.0], [s.range - 0.1, 0.0],
                      [3.0 * math.cos(s.half_fov + 0.05), 3.0 * math.sin(s.half_fov + 0.05)]])
    geo = geometry(*_pairs(pose, cells))
    a = sector_alpha(geo, s.range, s.half_fov, LP.gamma_d, LP.gamma_a)
    assert np.all(np.linalg.norm(a.grad, axis=0) > 0.1)
    # DLC: a cell just outside the footprint pulls the footprint towards it.
    geo = geometry(*_pairs(pose, [[0.6, 0.0], [0.0, -0.6]]))
    a = dlc_alpha(geo, P.sensors.dlc.side, LP.epsilon)
    assert np.all(a.val < 0.5) and np.all(a.val > 0.1)
    assert a.grad[0, 0] > 0.5 and a.grad[1, 1] < -0.5  # moving +x / -y increases alpha


def test_dlc_proxy_is_the_square_footprint_and_rotates():
    grid = GridSpec(40, 40, 0.25)
    for heading in (0.0, math.pi / 5, 2.0):
        pose = np.array([5.0, 5.0, heading])
        hard = SquareFootprint(grid, P.sensors.dlc.side).cells(pose)
        rows, cols = np.mgrid[0:40, 0:40]
        cx, cy = grid.centre_of(rows.ravel(), cols.ravel())
        cells = np.stack([cx, cy], axis=1)
        geo = geometry(*_pairs(pose, cells), derivatives=False)
        alpha = dlc_alpha(geo, P.sensors.dlc.side, LP.epsilon).val
        lon, lat = geo.lon.val, geo.lat.val
        inner = (np.abs(lon) < 0.5 - 0.1) & (np.abs(lat) < 0.5 - 0.1)
        outer = (np.abs(lon) > 0.5 + 0.1) | (np.abs(lat) > 0.5 + 0.1)
        assert np.all(alpha[inner] > 0.5) and np.all(alpha[outer] < 0.5)
        assert set(np.flatnonzero(inner)) <= set(hard.tolist())


def test_jets_equal_finite_differences():
    rng = np.random.default_rng(3)
    poses = np.column_stack([rng.uniform(0, 4, 50), rng.uniform(0, 4, 50), rng.uniform(-3, 3, 50)])
    cells = rng.uniform(-2, 6, size=(50, 2))
    s = P.sensors.flc

    def f(ps, derivatives=True):
        geo = geometry(ps, cells, derivatives=derivatives)
        sec = sector_alpha(geo, s.range, s.half_fov, LP.gamma_d, LP.gamma_a) * linear_eta(
            geo.dist, s.range, s.error_slope, LP.gamma_d, LP.d_floor)
        return sec * dlc_alpha(geo, 1.0, LP.epsilon) if derivatives else sec

    jet = f(poses)
    eps = 1e-6
    for c in range(3):
        e = np.zeros(3)
        e[c] = eps
        up, dn = f(poses + e), f(poses - e)
        assert np.allclose((up.val - dn.val) / (2 * eps), jet.grad[c], atol=1e-6, rtol=1e-5)
        full = np.zeros((3, 50))
        full[:, :] = (up.grad - dn.grad) / (2 * eps)
        idx = {(0, 0): 0, (0, 1): 1, (0, 2): 2, (1, 1): 3, (1, 2): 4, (2, 2): 5}
        for r in range(3):
            key = (min(r, c), max(r, c))
            assert np.allclose(full[r], jet.hess[idx[key]], atol=1e-5, rtol=1e-4)


def test_fused_scout_jet_equals_the_product_of_jets():
    """scout_jet (the objective's fast path) = sector_alpha * linear_eta, value, gradient, Hessian."""
    from himos_planning.local_planner.soft_fov import scout_jet

    rng = np.random.default_rng(8)
    n = 400
    poses = np.column_stack([rng.uniform(0, 4, n), rng.uniform(0, 4, n), rng.uniform(-3, 3, n)])
    cells = rng.uniform(-5, 9, size=(n, 2))
    for s in (P.sensors.fls, P.sensors.flc):
        for derivatives in (True, False):
            geo = geometry(poses, cells, derivatives=derivatives)
            ref = sector_alpha(geo, s.range, s.half_fov, LP.gamma_d, LP.gamma_a) * linear_eta(
                geo.dist, s.range, s.error_slope, LP.gamma_d, LP.d_floor)
            got = scout_jet(geo, s.range, s.half_fov, s.error_slope, LP.gamma_d, LP.gamma_a, LP.d_floor)
            assert np.allclose(got.val, ref.val, rtol=1e-12, atol=1e-14)
            if derivatives:
                assert np.allclose(got.grad, ref.grad, rtol=1e-10, atol=1e-12)
                assert np.allclose(got.hess, ref.hess, rtol=1e-10, atol=1e-12)
            else:
                assert got.grad is None


# -- belief dynamics (Sec. V-B) ----------------------------------------------------------------
def test_eta_against_hand_computed_values():
    s = P.sensors.fls
    d = np.array([3.0, 6.0, 1.5])
    geo = geometry(*_pairs(np.zeros(3), np.column_stack([d, np.zeros(3)])), 0.0, derivatives=False)
    eta = linear_eta(geo.dist, s.range, s.error_slope, LP.gamma_d).val
    # Eq. (6) at d = 3 m: P_TP = 0.95, P_FP = 0.05: 0.5 (|log 19| + |log 19|) = log 19.
    # (d = 6 m sits on the soft clamp: within 1/gamma_d * log 2 of eta(R).)
    for dist, value in zip(d, eta):
        tp, fp = 1 - 0.1 * dist / 6, 0.1 * dist / 6
        exact = 0.5 * (abs(math.log(tp / fp)) + abs(math.log((1 - fp) / (1 - tp))))
        tol = 0.05 if dist == 6.0 else 1e-3
        assert value == pytest.approx(exact, rel=tol)
    assert eta[0] == pytest.approx(math.log(19), rel=1e-3)


def test_h_proxy_values_monotone_and_curvature():
    h, d1, d2 = h_proxy(np.array([0.0, 1.0, 3.0]))
    assert h[0] == pytest.approx(math.log(2))
    s1 = 1 / (1 + math.exp(-1))
    assert h[1] == pytest.approx(math.log(1 + math.e) - s1)
    lam = np.linspace(0, 15, 3001)
    h, d1, d2 = h_proxy(lam)
    assert np.all(np.diff(h) < 0) and np.all(d1[1:] < 0)
    # Convex where the paper uses it for confident cells (Lambda > 1.543); concave near 0
    # (the maximum of the binary entropy): the paper's "convex" holds only on that range.
    assert np.all(d2[lam > 1.55] > 0) and np.all(d2[lam < 1.53] < 0)
    num = np.gradient(h, lam)
    assert np.allclose(num[5:-5], d1[5:-5], atol=1e-4)


def test_p_samp_saturates():
    ps, d1, _ = p_samp(np.array([0.0, 1.0, 4.0]), LP.lambda_samp)
    assert ps[0] == 0.0 and ps[1] == pytest.approx(1 - math.exp(-1)) and ps[2] > 0.98
    assert d1[0] > d1[1] > d1[2] > 0


def test_pool_mean_handles_partial_blocks():
    a = np.arange(30, dtype=float).reshape(5, 6)
    m = pool_mean(a.ravel(), (5, 6), 4)
    assert m.shape == (2, 2)
    assert m[0, 0] == pytest.approx(a[:4, :4].mean()) and m[1, 1] == pytest.approx(a[4:, 4:].mean())


# -- objective and culling ---------------------------------------------------------------------
def _mission_snapshot(seed=0):
    from himos_sim.simulator import Simulator
    from himos_sim.world.reef_generator import generate_reef

    world = generate_reef(seed=seed, difficulty="medium", size_m=50.0)
    sim = Simulator(world, np.array([20.0, 20.0, 0.4]), P, seed)
    belief = Belief(world.grid, P.belief, fls_model(P), flc_model(P))
    for k in range(60):
        belief.update(sim.sense())
        sim.step(np.array([0.5, 0.0, 0.1 * math.sin(k / 6)]))
    return world, belief, sim.pose


def test_culling_changes_j_by_less_than_1e6_relative():
    world, belief, x0 = _mission_snapshot()
    snap = snapshot(belief, LP.delta, LP.pool_factor)
    H = LP.h_max
    culled = InfoObjective(snap, x0, H, P)
    full = InfoObjective(snap, x0, H, P, cull=False)
    assert culled.n_pairs < 0.6 * full.n_pairs
    rng = np.random.default_rng(0)
    for _ in range(10):
        u = clip_plan(rng.uniform([-0.5, -0.5, -1], [0.5, 0.5, 1], (H, 3)), 0.5, 1.0)
        xs = rollout(x0, u, 0.5)[1:]
        j_full, j_cull = full.value(xs), culled.value(xs)
        assert abs(j_full - j_cull) <= 1e-6 * abs(j_full)


def test_objective_derivatives_equal_finite_differences():
    world, belief, x0 = _mission_snapshot(seed=1)
    snap = snapshot(belief, 0.5, LP.pool_factor, centre=x0, radius=15.0)  # low delta: some candidates
    assert len(snap.cand_xy) > 0
    H = 6
    obj = InfoObjective(snap, x0, H, P)
    xs = rollout(x0, straight_line(x0, x0[:2] + [3.0, 1.0], H, 0.5, 1.0, 0.5), 0.5)[1:]
    j, g, hess = obj.derivatives(xs)
    assert j == pytest.approx(obj.value(xs))
    eps = 1e-6
    flat = xs.ravel()
    for idx in range(0, 3 * H, 2):
        e = np.zeros(3 * H)
        e[idx] = eps
        num = (obj.value((flat + e).reshape(H, 3)) - obj.value((flat - e).reshape(H, 3))) / (2 * eps)
        assert num == pytest.approx(g.ravel()[idx], abs=1e-4, rel=1e-4)
        gnum = (obj.derivatives((flat + e).reshape(H, 3))[1] - obj.derivatives((flat - e).reshape(H, 3))[1]) / (2 * eps)
        assert np.allclose(gnum.ravel(), hess[:, idx], atol=1e-3, rtol=1e-3)
    assert np.allclose(hess, hess.T)


class _ReferenceObjective:
    """J_scout + J_samp and its derivatives as computed before issue 23: numpy over the Jet form
    of soft_fov.py (geometry, scout_jet, dlc_alpha), two passes per evaluation, nothing kept.
    The production objective (compiled kernels, a kept value pass, shared FLS/FLC geometry) must
    equal it bit for bit; the tests here also use it as an objective independent of the planner's."""

    def __init__(self, snap, x0, horizon, params, cull=True):
        lp, s = params.local_planner, params.sensors
        self.p, self.horizon, self.snap, self.fls, self.flc, self.side = lp, horizon, snap, s.fls, s.flc, s.dlc.side
        step, p0 = params.vehicle.v_max * params.vehicle.dt, np.asarray(x0, dtype=float)[:2]
        self.pairs = {
            "fls": objective_pairs(snap.act_xy, p0, horizon, step, s.fls.range + lp.cull_sigmas / lp.gamma_d, cull),
            "flc": objective_pairs(snap.act_xy, p0, horizon, step, s.flc.range + lp.cull_sigmas / lp.gamma_d, cull),
            "dlc": objective_pairs(snap.cand_xy, p0, horizon, step,
                                   math.sqrt(2.0) * (s.dlc.side / 2.0 + lp.cull_sigmas * lp.epsilon), cull)}
        self.h0 = {"fls": h_proxy(snap.lam0_fls)[0], "flc": h_proxy(snap.lam0_flc)[0]}

    def _jet(self, which, poses, pairs, derivatives):
        geo = geometry(poses, pairs.xy, derivatives=derivatives, step=pairs.k)
        if which == "dlc":
            return dlc_alpha(geo, self.side, self.p.epsilon).scale(self.p.eta_down)
        s = self.fls if which == "fls" else self.flc
        return scout_jet(geo, s.range, s.half_fov, s.error_slope, self.p.gamma_d, self.p.gamma_a, self.p.d_floor)

    def _pieces(self, poses, derivatives):
        for which in ("fls", "flc", "dlc"):
            pairs = self.pairs[which]
            if pairs.k.size == 0:
                yield which, 0.0, None, None, pairs
                continue
            jet = self._jet(which, poses, pairs, False)
            lam0 = np.zeros(pairs.n_cells) if which == "dlc" else (
                self.snap.lam0_fls if which == "fls" else self.snap.lam0_flc)
            lam = lam0 + np.bincount(pairs.i, weights=jet.val, minlength=pairs.n_cells)
            if which == "dlc":
                ps, d1, d2 = p_samp(lam, self.p.lambda_samp)
                w = -self.p.w_samp
                phi, d1, d2 = w * ps, w * d1, w * d2
            else:
                w = self.p.w_sub if which == "fls" else self.p.w_search
                h, d1, d2 = h_proxy(lam)
                phi, d1, d2 = w * (h - self.h0[which]), w * d1, w * d2
            if derivatives:
                pairs = pairs.subset(jet.val > DERIV_THRESHOLD)
                jet = self._jet(which, poses, pairs, True) if pairs.k.size else None
            yield which, float(phi.sum()), jet, (d1, d2), pairs

    def value(self, poses):
        v = {w: val for w, val, *_ in self._pieces(np.asarray(poses, dtype=float), False)}
        return v["fls"] + v["flc"] + v["dlc"]

    def derivatives(self, poses):
        poses = np.asarray(poses, dtype=float)
        H = self.horizon
        total, grad, hess, blocks = 0.0, np.zeros((H, 3)), np.zeros((3 * H, 3 * H)), np.zeros((H, 6))
        for _, val, jet, ds, pairs in self._pieces(poses, True):
            if jet is None:
                continue
            total += val
            w1 = ds[0][pairs.i]
            for c in range(3):
                grad[:, c] += np.bincount(pairs.k, weights=w1 * jet.grad[c], minlength=H)
            for e in range(6):
                blocks[:, e] += np.bincount(pairs.k, weights=w1 * jet.hess[e], minlength=H)
            used, local = np.unique(pairs.i, return_inverse=True)
            G = np.zeros((used.size, 3 * H))
            for c in range(3):
                G[local, 3 * pairs.k + c] = jet.grad[c]
            hess += G.T @ (G * ds[1][used][:, None])
        idx = 3 * np.arange(H)
        for e, (a, b) in enumerate(HESS_INDEX):
            hess[idx + a, idx + b] += blocks[:, e]
            if a != b:
                hess[idx + b, idx + a] += blocks[:, e]
        return total, grad, hess


def _bits(a) -> bytes:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64)).tobytes()


@pytest.mark.parametrize("cull", [True, False])
def test_objective_equals_the_reference_implementation_bit_for_bit(cull):
    """Issue 23: the compiled objective computes the Jet form's floating-point operations in its
    order, so J, the gradient and the Hessian are the reference's to the last bit (zeros' signs
    included), at the plans the planner evaluates and at the same plan twice (the kept value pass)."""
    world, belief, x0 = _mission_snapshot(seed=1)
    rng = np.random.default_rng(5)
    for delta, H, radius in ((LP.delta, 20, 24.0), (0.5, 8, 15.0), (0.5, 37, 30.0)):
        snap = snapshot(belief, delta, LP.pool_factor, centre=x0, radius=radius)
        new, ref = InfoObjective(snap, x0, H, P, cull=cull), _ReferenceObjective(snap, x0, H, P, cull=cull)
        plans = [straight_line(x0, x0[:2] + [4.0, -2.0], H, 0.5, 1.0, 0.5),
                 clip_plan(rng.uniform([-0.5, -0.5, -1], [0.5, 0.5, 1], (H, 3)), 0.5, 1.0)]
        for u in plans:
            xs = rollout(x0, u, 0.5)[1:]
            for _ in range(2):                 # the second evaluation reads the kept value pass
                assert _bits(new.value(xs)) == _bits(ref.value(xs))
                got, want = new.derivatives(xs), ref.derivatives(xs)
                assert _bits(got[0]) == _bits(want[0])
                assert _bits(got[1]) == _bits(want[1])
                assert _bits(got[2]) == _bits(want[2])
    assert len(snap.cand_xy) > 0                 # the DLC term was part of it


# -- the NLP and the planner -------------------------------------------------------------------
@pytest.mark.parametrize("horizon", [8, 23])
def test_expanded_nlp_functions_equal_the_mx_ones_bit_for_bit(horizon):
    """Issue 23: the constraints' Jacobian and the rest of the Lagrangian's Hessian are SX
    expansions of the MX expressions; every function IPOPT calls gives the MX build's outputs
    to the last bit, with the same sparsity (so MUMPS sees the same matrices)."""
    from himos_planning.local_planner.nlp import LocalNlp

    world, belief, x0 = _mission_snapshot(seed=1)
    snap = snapshot(belief, 0.5, LP.pool_factor, centre=x0, radius=20.0)
    fast, ref = (LocalNlp(horizon, P, world.grid.extent, expand=e) for e in (True, False))
    rng = np.random.default_rng(7)
    for name in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l"):
        fa, fb = fast.solver.get_function(name), ref.solver.get_function(name)
        assert [fa.sparsity_out(i) for i in range(fa.n_out())] == [fb.sparsity_out(i) for i in range(fb.n_out())]
        for _ in range(5):
            x = rollout(x0, clip_plan(rng.uniform([-0.5, -0.5, -1], [0.5, 0.5, 1], (horizon, 3)), 0.5, 1.0), 0.5)
            args = {"x": np.concatenate([x.ravel(), rng.normal(0, 0.3, 3 * horizon)]),
                    "p": fast.parameters(x0, x0[:2] + 3.0, rng.normal(0, 0.2, 3), horizon)}
            if name == "nlp_hess_l":
                args.update(lam_f=rng.uniform(0.5, 2), lam_g=rng.normal(0, 3, fa.size1_in(3)))
            for nlp in (fast, ref):
                nlp.info.objective = InfoObjective(snap, x0, horizon, P)
                nlp.info.reset()
            got, want = fa.call(args), fb.call(args)
            for key in want:
                assert _bits(got[key].nonzeros()) == _bits(want[key].nonzeros()), (name, key)


def _toy_belief(size_m=20.0):
    n = int(size_m / 0.25)
    grid = GridSpec(n, n, 0.25)
    return Belief(grid, P.belief, fls_model(P), flc_model(P))


def _known(belief: Belief):
    belief.l_s[:] = P.belief.l_min
    belief.l_c[:] = P.belief.l_min
    return belief


def _check_feasible(plan, x0):
    v = np.hypot(plan.u[:, 0], plan.u[:, 1])
    assert np.all(v <= P.vehicle.v_max + 1e-9) and np.all(np.abs(plan.u[:, 2]) <= P.vehicle.omega_max + 1e-9)
    assert np.all(np.isfinite(plan.u))
    assert np.allclose(rollout(x0, plan.u, P.vehicle.dt), plan.x, atol=1e-6)


def _check_never_worse(planner, plan):
    """The executed plan is never worse in J than any of its candidates, recomputed from the
    controls: J of ``plan.u`` and of every recorded warm start through the reference objective
    (not the planner's own figures) plus the NLP's J_reg at the cycle's parameters."""
    rec = planner.recorded[-1]
    x0, H, p = rec["x0"], rec["horizon"], rec["p"]
    nlp = planner.nlp(H)
    ref = _ReferenceObjective(rec["snapshot"], x0, H, P)

    def cost(u):
        x = rollout(x0, u, P.vehicle.dt)
        j = ref.value(x[1:]) + float(nlp.j_reg(nlp.pack(x, u), p))
        return j if math.isfinite(j) else math.inf

    j_exec = cost(plan.u)
    tol = 1e-9 * max(1.0, abs(j_exec))
    assert j_exec == pytest.approx(plan.cost, rel=1e-12, abs=1e-12) or not math.isfinite(plan.cost)
    for name, u in rec["candidates"].items():
        assert j_exec <= cost(u) + tol, name
    assert j_exec <= min(plan.candidate_costs.values()) + tol


def test_known_map_no_candidates_goes_to_v_next():
    belief = _known(_toy_belief())
    planner = LocalPlanner(belief.grid, P_DET)
    planner.recorded = []
    x0 = np.array([5.0, 5.0, 0.0])
    v_next = np.array([8.0, 9.0])
    plan = planner.plan(x0, belief, v_next, t_local_remaining=12.0)
    _check_feasible(plan, x0)
    assert np.hypot(*(plan.x[-1, :2] - v_next)) < 0.5
    _check_never_worse(planner, plan)


def test_confident_candidate_beside_the_vehicle_is_flown_over():
    belief = _known(_toy_belief())
    g = belief.grid
    r, c = g.cell_of(10.0 + 0.1, 11.6 + 0.1)  # 1.6 m to the left of a vehicle at (10, 10) heading east
    flat = int(r * g.width + c)
    belief.l_c[flat] = P.belief.l_max
    belief.l_s[flat] = P.belief.l_max
    assert belief.target_prob()[flat] > LP.delta
    planner = LocalPlanner(g, P_DET)
    x0 = np.array([10.0, 10.0, 0.0])
    plan = planner.plan(x0, belief, np.array([16.0, 10.0]), t_local_remaining=40.0)
    _check_feasible(plan, x0)
    target = np.array(g.centre_of(r, c))
    fp = SquareFootprint(g, P.sensors.dlc.side)
    covered = any(flat in set(fp.cells(x).tolist()) for x in plan.x[1:])
    assert covered, "the DLC footprint never passes over the candidate"
    assert np.min(np.hypot(plan.x[:, 0] - target[0], plan.x[:, 1] - target[1])) < 0.5


def test_unexplored_region_ahead_is_swept_by_the_sectors():
    belief = _known(_toy_belief())
    g = belief.grid
    rows, cols = np.mgrid[0:g.height, 0:g.width]
    cx, cy = g.centre_of(rows, cols)
    unknown = ((cx > 12) & (cx < 16) & (cy > 6) & (cy < 14)).ravel()
    belief.l_s[unknown] = 0.0
    belief.l_c[unknown] = 0.0
    planner = LocalPlanner(g, P_DET)
    x0 = np.array([10.0, 10.0, math.pi / 2])  # heading north, the region lies east
    plan = planner.plan(x0, belief, None, t_local_remaining=12.0)
    _check_feasible(plan, x0)
    fov = SectorFov(g, P.sensors.flc.range, P.sensors.flc.half_fov)
    seen = set()
    for x in plan.x[1:]:
        seen |= set(fov.cells(x)[0].tolist())
    frac = len(seen & set(np.flatnonzero(unknown).tolist())) / unknown.sum()
    idle = set()
    for x in rollout(x0, np.zeros((plan.horizon, 3)), 0.5)[1:]:
        idle |= set(fov.cells(x)[0].tolist())
    assert frac > 0.3 and frac > 2 * len(idle & set(np.flatnonzero(unknown).tolist())) / unknown.sum()


def test_mission_plans_are_feasible_and_never_worse_than_their_candidates():
    world, belief, x0 = _mission_snapshot(seed=2)
    planner = LocalPlanner(world.grid, P_DET)
    planner.recorded = []
    from himos_sim.simulator import Simulator

    sim = Simulator(world, x0, P, 5)
    u_prev = np.zeros(3)
    for cycle in range(6):
        plan = planner.plan(sim.pose, belief, np.array([30.0, 35.0]), t_local_remaining=60.0 - 2 * cycle,
                            u_prev=u_prev)
        _check_feasible(plan, sim.pose)
        _check_never_worse(planner, plan)
        assert set(plan.candidate_costs) >= {"straight"} and (cycle == 0 or "shifted" in plan.candidate_costs)
        for u in plan.u[:LP.n_exec]:
            sim.step(u)
            belief.update(sim.sense())
            u_prev = u
    assert len(planner.recorded) == 6 and planner.stats.solves == 6


def test_solver_failure_falls_back_to_a_feasible_candidate():
    world, belief, x0 = _mission_snapshot(seed=3)
    tight = dataclasses.replace(P, local_planner=dataclasses.replace(LP, max_iter=1))
    planner = LocalPlanner(world.grid, tight)
    planner.recorded = []
    plan = planner.plan(x0, belief, np.array([40.0, 40.0]), t_local_remaining=30.0)
    _check_feasible(plan, x0)
    assert planner.stats.failures == 1
    _check_never_worse(planner, plan)
    # A poisoned objective (NaN everywhere) cannot reach the vehicle: the straight line is used.
    belief.l_s[:] = np.nan
    with np.errstate(invalid="ignore"):
        plan = planner.plan(x0, belief, np.array([40.0, 40.0]), t_local_remaining=30.0)
    assert plan.status == FALLBACK_STRAIGHT
    assert np.all(np.isfinite(plan.u)) and np.all(np.isfinite(plan.x))
    assert planner.stats.fallbacks >= 1


@pytest.mark.slow
def test_work_budget_cuts_a_solve_at_the_same_iterate_every_time():
    """The anytime cut counts pair evaluations, not seconds: a cut solve repeats exactly."""
    world, belief, x0 = _mission_snapshot(seed=3)
    full = LocalPlanner(world.grid, dataclasses.replace(P_DET, local_planner=dataclasses.replace(
        P_DET.local_planner, work_budget=0.0)))
    ref = full.plan(x0, belief, np.array([40.0, 40.0]), t_local_remaining=30.0)
    used = full.nlp(ref.horizon).info.work
    assert ref.iterations > 3 and used > 0
    budget = used / 3.0
    cut_params = dataclasses.replace(P_DET, local_planner=dataclasses.replace(P_DET.local_planner,
                                                                              work_budget=budget))
    planners = [LocalPlanner(world.grid, cut_params) for _ in range(2)]
    for planner in planners:
        planner.recorded = []
    a, b = (planner.plan(x0, belief, np.array([40.0, 40.0]), 30.0) for planner in planners)
    assert a.solver_status == "User_Requested_Stop" and a.iterations < ref.iterations
    assert a.iterations == b.iterations and np.array_equal(a.u, b.u) and a.cost == b.cost
    _check_feasible(a, x0)
    _check_never_worse(planners[0], a)


def test_bad_pose_is_rejected():
    belief = _toy_belief()
    with pytest.raises(ValueError, match="pose must be 3 finite numbers"):
        LocalPlanner(belief.grid, P).plan(np.array([np.nan, 0, 0]), belief, None, 10.0)


def test_jet_product_rule():
    a = Jet(np.array([2.0]), np.array([[1.0], [0.0], [0.0]]), np.zeros((6, 1)))
    b = Jet(np.array([3.0]), np.array([[0.0], [1.0], [0.0]]), np.zeros((6, 1)))
    ab = a * b
    assert ab.val[0] == 6.0 and ab.grad[:, 0].tolist() == [3.0, 2.0, 0.0]
    assert ab.hess[1, 0] == 1.0 and ab.hess[0, 0] == 0.0


def test_windowed_snapshot_equals_pooling_the_whole_map():
    """The snapshot reads only a block-aligned window (no growth with the map): same cells, same
    values, same order as pooling the whole map and then cutting the disc."""
    grid = GridSpec(203, 197, 0.25)            # not a multiple of the pool factor: partial edge blocks
    belief = Belief(grid, P.belief, fls_model(P), flc_model(P))
    rng = np.random.default_rng(11)
    belief.l_s[:] = rng.uniform(-6.9, 6.9, grid.size).astype(np.float32)
    belief.l_c[:] = rng.uniform(-6.9, 6.9, grid.size).astype(np.float32)
    belief.dlc_covered[rng.random(grid.size) < 0.2] = True
    f = LP.pool_factor
    whole = snapshot(belief, 0.6, f)
    for centre, radius in (((25.0, 24.0), 9.3), ((1.0, 48.0), 12.0), ((49.2, 0.3), 30.0), ((-3.0, 20.0), 5.0)):
        c = np.array(centre)
        snap = snapshot(belief, 0.6, f, centre=c, radius=radius)
        keep = np.hypot(*(whole.act_xy - c).T) <= radius
        near = np.hypot(*(whole.cand_xy - c).T) <= radius
        assert snap.act_xy.shape[0] == keep.sum() and snap.cand_xy.shape[0] == near.sum()
        assert np.array_equal(snap.act_xy, whole.act_xy[keep])
        assert np.allclose(snap.lam0_fls, whole.lam0_fls[keep], rtol=1e-12, atol=1e-12)
        assert np.allclose(snap.lam0_flc, whole.lam0_flc[keep], rtol=1e-12, atol=1e-12)
        assert np.array_equal(snap.cand_flat, whole.cand_flat[near]) and np.array_equal(snap.cand_xy, whole.cand_xy[near])
    # and the whole-map snapshot is the plain pooling of the two |log-odds| layers
    ref = pool_mean(np.abs(belief.target_logodds()), grid.shape, f).ravel()
    assert np.allclose(whole.lam0_flc, ref, rtol=1e-12)


@pytest.mark.slow
def test_horizon_follows_t_local_up_to_the_cap():
    """Sec. V-E: H = floor(T_local,remaining / dt), within [h_min, h_max]; the cap is >= 60 steps."""
    grid = GridSpec(80, 80, 0.25)
    planner = LocalPlanner(grid, P)
    assert LP.h_max >= 60 and LP.h_min == 2 * LP.n_exec
    for t_rem, h in ((0.0, LP.h_min), (3.9, LP.h_min), (4.0, 8), (12.0, 24), (23.9, 47), (24.0, 48),
                     (29.99, 59), (30.0, 60), (LP.h_max * 0.5 + 40.0, LP.h_max)):
        assert planner.horizon_for(t_rem) == min(max(h, LP.h_min), LP.h_max), t_rem
    # the terminal pull sits where T_local runs out, also when the horizon is held at h_min
    for t_rem, k in ((0.2, 1), (2.2, 4), (3.99, 7), (4.0, 8), (17.3, 34), (30.0, 60), (100.0, LP.h_max)):
        assert planner.terminal_step(t_rem, planner.horizon_for(t_rem)) == min(k, LP.h_max), t_rem
    belief = _known(_toy_belief())
    planner = LocalPlanner(belief.grid, P_DET)
    for t_rem in (6.0, 17.3, 26.0):
        plan = planner.plan(np.array([5.0, 5.0, 0.0]), belief, np.array([9.0, 6.0]), t_local_remaining=t_rem)
        assert plan.horizon == int(t_rem / 0.5) and plan.u.shape == (plan.horizon, 3)


class _FixedDirectives:
    """A global backend that hands out given target regions one after the other, then 'exhausted'."""

    def __init__(self, targets, t_local_of, half_size):
        self.targets, self.t_local_of, self.half = list(targets), t_local_of, half_size
        self.issued = 0

    def plan(self, pose, belief, t_remaining, visits):
        from himos_core.planner_api import Directive, PlanStats

        if self.issued >= len(self.targets):
            return Directive.none_left(pose, PlanStats.unsolved())
        v = np.asarray(self.targets[self.issued], float)
        self.issued += 1
        return Directive.to_region(P.global_planner, v, self.issued, "micro", self.half,
                                   self.t_local_of(float(np.hypot(*(v - pose[:2])))), np.zeros((0, 2)),
                                   np.zeros(0, int), PlanStats.unsolved())


@pytest.mark.slow
def test_directives_a_few_metres_away_are_mostly_reached_within_t_local():
    """Issue 15: on a reef with coral all around, micro regions 3-6 m away are entered within
    T_local = c ||e|| more often than not, despite the detours the candidates tempt.  Judged over
    four seeds (issue 34: one chaotic mission decides nothing): in portable numerics 9 of the 12
    directives are reached, 3 time out (1.4-2.3 m short of the region); with all five targets of
    the older test 13 of 20.  A timeout ends a directive within one control step of T_local."""
    from himos_planning.hierarchy import HimosPlanner
    from himos_sim.runner.mission import run_mission
    from himos_sim.world.reef_generator import generate_reef

    world = generate_reef(seed=4, difficulty="hard", size_m=20.0)
    assert world.total_targets > 30                       # tempting detours about
    gp = P.global_planner
    targets = [(14.0, 10.0), (14.0, 14.0), (10.0, 16.5)]
    reached, issued, sampled = 0, 0, []
    for seed in range(4):
        backend = _FixedDirectives(targets, lambda e: max(gp.c * e, gp.t_local_min), 0.5 * gp.micro_size)
        planner = HimosPlanner(backend_factory=lambda ctx: backend)
        res = run_mission(world, planner, np.array([10.0, 10.0, 0.0]), 90.0, seed, P_DET)
        log = [d for d in planner.directive_log() if not d["exhausted"]]
        assert len(log) == len(targets), log
        for d in log:               # a timeout ends at the first control step past T_local
            assert d["outcome"] in ("reached", "timeout"), log
            limit = d["t_local"] + (P.vehicle.dt if d["outcome"] == "timeout" else 0.0)
            assert d["t_end"] - d["t"] <= limit, log
        reached += sum(d["outcome"] == "reached" for d in log)
        issued += len(log)
        sampled.append(res.sampled)
    assert reached >= issued / 2, (reached, issued)
    assert min(sampled) > 0
