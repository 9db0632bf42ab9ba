"""Warm starts and plan utilities of the local planner (HIMoS Sec. V): admissible control
sequences the NLP starts from and competes with (planner.py), and the rollout of a plan through
the vehicle's own step function.
"""
from __future__ import annotations

import math

import numpy as np

from himos_core.vehicle import step, wrap


def rollout(x0: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """States x_0..x_H of controls u (H, 3) from x0, with the vehicle's own step function."""
    xs = [np.asarray(x0, dtype=float)]
    for uk in u:
        xs.append(step(xs[-1], uk, dt))
    return np.asarray(xs)


def clip_plan(u: np.ndarray, v_max: float, omega_max: float) -> np.ndarray:
    """Project every control of a plan onto the admissible set (removes solver round-off)."""
    u = np.array(u, dtype=float)
    speed = np.hypot(u[:, 0], u[:, 1])
    scale = np.where(speed > v_max, v_max / np.maximum(speed, 1e-12), 1.0)
    u[:, :2] *= scale[:, None]
    u[:, 2] = np.clip(u[:, 2], -omega_max, omega_max)
    return u


def _towards(x: np.ndarray, target: np.ndarray, v_max: float, omega_max: float, dt: float) -> np.ndarray:
    """One admissible control moving straight at v_max towards ``target`` (landing on it) while
    the heading turns towards it at most omega_max."""
    delta = np.asarray(target, dtype=float) - x[:2]
    dist = math.hypot(delta[0], delta[1])
    if dist < 1e-6:
        return np.zeros(3)
    speed = min(v_max, dist / dt)
    err = wrap(math.atan2(delta[1], delta[0]) - x[2])
    c, s = math.cos(x[2]), math.sin(x[2])
    vx, vy = speed * delta[0] / dist, speed * delta[1] / dist
    return np.array([c * vx + s * vy, -s * vx + c * vy, max(-omega_max, min(omega_max, err / dt))])


def straight_line(x0: np.ndarray, target: np.ndarray | None, horizon: int, v_max: float, omega_max: float,
                  dt: float) -> np.ndarray:
    """Fallback controls: head for ``target`` at v_max (landing on it), turning at <= omega_max.

    Without a target the vehicle keeps its heading at v_max.
    """
    u = np.zeros((horizon, 3))
    x = np.asarray(x0, dtype=float).copy()
    for k in range(horizon):
        u[k] = [v_max, 0.0, 0.0] if target is None else _towards(x, target, v_max, omega_max, dt)
        x = step(x, u[k], dt)
    return u


def candidate_tour(x0: np.ndarray, cand_xy: np.ndarray, target: np.ndarray | None, horizon: int, v_max: float,
                   omega_max: float, dt: float, footprint_half: float) -> np.ndarray | None:
    """Warm-start controls visiting the sampling candidates greedily (nearest first), then ``target``.

    A gradient method only feels a candidate within the DLC proxy's boundary band (~0.5 m), so a
    start that already flies over the nearby candidates lets IPOPT refine a sampling tour rather
    than discover one.  Returns None when no candidate is within reach of the horizon.
    """
    reach = v_max * horizon * dt
    d0 = np.hypot(cand_xy[:, 0] - x0[0], cand_xy[:, 1] - x0[1]) if len(cand_xy) else np.zeros(0)
    left = cand_xy[d0 <= reach]
    if len(left) == 0:
        return None
    u = np.zeros((horizon, 3))
    x = np.asarray(x0, dtype=float).copy()
    for k in range(horizon):
        # Candidates under the footprint now count as visited.
        if len(left):
            near = np.hypot(left[:, 0] - x[0], left[:, 1] - x[1])
            left = left[near > footprint_half * 0.7]
        if len(left):
            near = np.hypot(left[:, 0] - x[0], left[:, 1] - x[1])
            goal = left[int(np.argmin(near))]
        else:
            goal = target
        u[k] = [v_max, 0.0, 0.0] if goal is None else _towards(x, goal, v_max, omega_max, dt)
        x = step(x, u[k], dt)
    return u
