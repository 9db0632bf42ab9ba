"""SE(2) kinematics, actuation limits (Tab. I) and the map boundary."""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.vehicle import Vehicle, clip_control, step, wrap

LIMITS = load_params().vehicle


def test_body_frame_kinematics():
    x = np.array([1.0, 2.0, math.pi / 2])
    nxt = step(x, np.array([0.4, 0.2, 0.5]), 0.5)
    # surge along +y (heading north), sway along -x
    assert nxt == pytest.approx([1.0 - 0.1, 2.0 + 0.2, math.pi / 2 + 0.25])


def test_limits_are_enforced_and_counted():
    u, clipped = clip_control(np.array([0.3, 0.4, -0.2]), LIMITS)
    assert not clipped and u == pytest.approx([0.3, 0.4, -0.2])
    u, clipped = clip_control(np.array([0.6, 0.8, 2.0]), LIMITS)
    assert clipped and math.hypot(u[0], u[1]) == pytest.approx(0.5) and u[2] == 1.0
    v = Vehicle(np.array([5.0, 5.0, 0.0]), LIMITS, (0.0, 10.0, 0.0, 10.0))
    v.apply(np.array([1.0, 0.0, 0.0]))
    v.apply(np.array([0.5, 0.0, -1.0]))
    assert v.clipped == 1 and v.x[0] == pytest.approx(5.5)


@pytest.mark.parametrize("bad", [[np.nan, 0, 0], [0, np.inf, 0], [0, 0]])
def test_non_finite_command_rejected(bad):
    v = Vehicle(np.array([5.0, 5.0, 0.0]), LIMITS, (0.0, 10.0, 0.0, 10.0))
    with pytest.raises(ValueError, match="control must be 3 finite numbers"):
        v.apply(np.array(bad, dtype=float))
    assert v.x == pytest.approx([5.0, 5.0, 0.0])


def test_vehicle_stays_inside_the_map():
    v = Vehicle(np.array([9.9, 0.1, 0.0]), LIMITS, (0.0, 10.0, 0.0, 10.0))
    for _ in range(10):
        v.apply(np.array([0.5, -0.5, 0.0]))
    assert 0.0 < v.x[0] < 10.0 and 0.0 < v.x[1] < 10.0
    assert v.boundary_hits == 10
    with pytest.raises(ValueError, match="outside the map"):
        Vehicle(np.array([11.0, 5.0, 0.0]), LIMITS, (0.0, 10.0, 0.0, 10.0))


def test_wrap():
    assert wrap(3 * math.pi) == pytest.approx(-math.pi)
    assert wrap(-0.5) == pytest.approx(-0.5)
