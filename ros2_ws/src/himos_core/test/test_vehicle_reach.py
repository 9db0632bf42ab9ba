"""The forward-flight reach-time bound (issue 26, ``t_local_mode: dynamics``) against the vehicle model.

The bound is only useful if nothing the vehicle can fly beats it: every forward manoeuvre flown with
the project's own kinematics (:class:`Vehicle`, Euler steps of :func:`step`, Tab. I's limits)
enters the region no sooner than the bound says.  And it is only informative if good manoeuvres
come close to it, so the best straight-and-turn manoeuvre is checked to be near it too.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.vehicle import Vehicle, reach_time_lower_bound, wrap

LIMITS = load_params().vehicle
V, W, DT = LIMITS.v_max, LIMITS.omega_max, LIMITS.dt


def _bound(pose, centre, half) -> float:
    return float(reach_time_lower_bound(pose, np.array([centre]), np.array([half]), V, W)[0])


def _inside(xy, centre, half) -> bool:
    return bool(np.max(np.abs(np.asarray(xy[:2]) - centre)) <= half + 1e-9)     # HasReached's square


def _nearest_point(xy, centre, half) -> np.ndarray:
    return np.clip(xy[:2], centre - half, centre + half)


def _fly(pose, centre, half, policy, max_steps=400) -> float:
    """Seconds until the simulated vehicle is first inside the square (checked at step ends, as
    HasReached is), flying ``policy(x, k) -> [v_x, 0, omega]``; inf if it never gets there."""
    veh = Vehicle(np.array(pose, dtype=float), LIMITS, (-100.0, 100.0, -100.0, 100.0))
    if _inside(veh.x, centre, half):
        return 0.0
    for k in range(1, max_steps + 1):
        veh.apply(policy(veh.x, k))
        if _inside(veh.x, centre, half):
            return k * DT
    return math.inf


def _aim(centre, half, arc: bool):
    """Steer at the nearest point of the square at full yaw rate: turn on the spot first (``arc``
    False) or fly the minimum-radius arc v_max / omega_max at full speed (``arc`` True), then
    straight.  Both are forward flight: surge >= 0, no sway."""
    def policy(x, k):
        goal = _nearest_point(x, centre, half)
        err = wrap(math.atan2(goal[1] - x[1], goal[0] - x[0]) - x[2])
        omega = float(np.clip(err / DT, -W, W))
        aligned = abs(err) <= W * DT
        return np.array([V if (arc or aligned) else 0.0, 0.0, omega])
    return policy


def _random_forward(rng):
    """Any forward command sequence: random surge in [0, v_max] and yaw rate in [-omega_max, omega_max]."""
    seq = np.column_stack([rng.uniform(0, V, 400), np.zeros(400), rng.uniform(-W, W, 400)])
    return lambda x, k: seq[k - 1]


def _random_case(rng):
    pose = np.array([rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-math.pi, math.pi)])
    half = float(rng.choice([0.5, 1.0, 2.0]))
    centre = pose[:2] + rng.uniform(-12, 12, 2)
    return pose, centre, half


@pytest.mark.slow
def test_the_bound_is_never_above_a_simulated_straight_and_turn_time():
    rng = np.random.default_rng(26)
    gaps = []
    for _ in range(300):
        pose, centre, half = _random_case(rng)
        bound = _bound(pose, centre, half)
        flown = {name: _fly(pose, centre, half, pol) for name, pol in
                 (("turn, then straight", _aim(centre, half, arc=False)),
                  ("arc, then straight", _aim(centre, half, arc=True)),
                  ("random forward", _random_forward(rng)))}
        for name, t in flown.items():
            assert t >= bound - 1e-9, (name, pose.tolist(), centre.tolist(), half, t, bound)
        best = min(flown["turn, then straight"], flown["arc, then straight"])
        assert math.isfinite(best)
        gaps.append(best - bound)
    # informative, not vacuous: the best of the two manoeuvres comes within a few steps of the bound
    # (whole steps, Euler heading lag and the bound's separate nearest point / best corner)
    assert np.median(gaps) <= 2 * DT and max(gaps) <= 6 * DT, (np.median(gaps), max(gaps))


def test_the_bound_in_closed_form():
    # inside the square: 0, whatever the heading
    assert _bound([1.0, 1.0, 2.0], [1.5, 0.8], 1.0) == 0.0
    # heading straight at it: d / v_max, the bound of any vehicle with that top speed
    assert _bound([0.0, 0.0, 0.0], [6.0, 0.0], 1.0) == pytest.approx(5.0 / V)
    # no heading given: d / v_max
    assert _bound([0.0, 0.0], [0.0, -6.0], 1.0) == pytest.approx(5.0 / V)
    # a small region square abeam at 5 m: turning by ~pi/2 while moving, then straight
    # (phi = angle to the nearest corner, d = distance to the nearest side)
    half = 0.01
    phi = math.atan2(5.0 - half, half)
    d = 5.0 - half
    assert _bound([0.0, 0.0, 0.0], [0.0, 5.0], half) == pytest.approx(phi / W + d / V - math.sin(phi) / W, rel=1e-9)
    # behind, far: the first pi/2 of the turn makes no progress towards it (sin phi' = 1), then the same
    t_behind = _bound([0.0, 0.0, 0.0], [-10.0, 0.0], half)
    assert t_behind == pytest.approx((math.pi - math.atan2(half, 10.0 - half)) / W + (10.0 - half) / V - 1.0 / W,
                                     rel=1e-9)
    # close abeam, inside the turning reach (k = d omega / v <= sin phi): arrives while turning
    t_close = _bound([0.0, 0.0, 0.0], [0.0, 0.3], half)
    phi_c, d_c = math.atan2(0.3 - half, half), 0.3 - half
    assert d_c * W / V <= math.sin(phi_c)
    assert t_close == pytest.approx((phi_c - math.asin(math.sin(phi_c) - d_c * W / V)) / W, rel=1e-9)


def test_the_bound_grows_with_the_heading_error_and_never_undercuts_d_over_v():
    rng = np.random.default_rng(7)
    centres = rng.uniform(-15, 15, (200, 2))
    halves = rng.choice([0.5, 1.0, 2.0], 200)
    for heading in np.linspace(-math.pi, math.pi, 13):
        t = reach_time_lower_bound([0.0, 0.0, heading], centres, halves, V, W)
        t_free = reach_time_lower_bound([0.0, 0.0], centres, halves, V, W)
        assert np.all(t >= t_free - 1e-12)
    # one region straight ahead at 8 m: turning the heading away never lowers the bound
    errs = np.linspace(0.0, math.pi, 50)
    t = [_bound([0.0, 0.0, e], [8.0, 0.0], 0.5) for e in errs]
    assert np.all(np.diff(t) >= -1e-12) and t[0] == pytest.approx(7.5 / V) and t[-1] > t[0] + 2.0
