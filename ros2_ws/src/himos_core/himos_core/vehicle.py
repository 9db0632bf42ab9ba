"""SE(2) holonomic vehicle at fixed altitude (HIMoS Sec. II, Tab. I).

State ``x = [x, y, theta]`` in the map frame; body-frame control ``u = [v_x, v_y, omega]``
(surge, sway, yaw rate).  :func:`step` is the discrete kinematics ``x_{t+1} = f(x_t, u_t, dt)``
shared with the local planner's NLP, so the plan and the simulated motion agree exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from himos_core.params.problem import VehicleParams


def step(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """One Euler step of the body-frame kinematics; heading not wrapped (see :func:`wrap`)."""
    c, s = math.cos(x[2]), math.sin(x[2])
    return np.array([
        x[0] + dt * (c * u[0] - s * u[1]),
        x[1] + dt * (s * u[0] + c * u[1]),
        x[2] + dt * u[2],
    ])


def wrap(angle: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def yaw_to_quaternion_zw(yaw: float) -> tuple[float, float]:
    """(q_z, q_w) of a rotation by ``yaw`` about +z, as carried by geometry_msgs/Pose."""
    return math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def quaternion_zw_to_yaw(qz: float, qw: float) -> float:
    return 2.0 * math.atan2(qz, qw)


def wire_pose(pose: np.ndarray) -> np.ndarray:
    """The pose as a planner receives it through a ROS message (yaw via a quaternion).

    The batch runner hands planners this same round-tripped pose, so the node graph and the batch
    runner feed identical numbers to the planners (the round trip changes yaw by ~1e-16 rad).
    """
    qz, qw = yaw_to_quaternion_zw(float(pose[2]))
    return np.array([float(pose[0]), float(pose[1]), quaternion_zw_to_yaw(qz, qw)])


def clip_control(u: np.ndarray, limits: VehicleParams) -> tuple[np.ndarray, bool]:
    """Project ``u`` onto the admissible set: planar speed <= v_max, |omega| <= omega_max.

    Returns the admissible control and whether it differed from ``u`` (beyond 1e-9, so a plan
    that sits exactly on the limit is not counted).
    """
    u = np.asarray(u, dtype=float)
    if u.shape != (3,) or not np.all(np.isfinite(u)):
        raise ValueError(f"control must be 3 finite numbers [v_x, v_y, omega], got {u!r}")
    out = u.copy()
    speed = math.hypot(u[0], u[1])
    if speed > limits.v_max:
        out[:2] *= limits.v_max / speed
    out[2] = min(max(u[2], -limits.omega_max), limits.omega_max)
    return out, bool(np.max(np.abs(out - u)) > 1e-9)


@dataclass
class Vehicle:
    """The simulated vehicle: applies admissible commands and keeps inside the map.

    Commands outside the limits are clipped and counted in ``clipped``; a step that would leave
    the map is stopped at the boundary (``boundary_hits``).
    """

    x: np.ndarray
    limits: VehicleParams
    bounds: tuple[float, float, float, float]  # x_min, x_max, y_min, y_max [m]
    clipped: int = 0
    boundary_hits: int = 0
    _margin: float = field(default=1e-6, repr=False)

    def __post_init__(self) -> None:
        self.x = np.asarray(self.x, dtype=float).copy()
        if self.x.shape != (3,) or not np.all(np.isfinite(self.x)):
            raise ValueError(f"start pose must be 3 finite numbers [x, y, yaw], got {self.x!r}")
        x_min, x_max, y_min, y_max = self.bounds
        if not (x_min <= self.x[0] <= x_max and y_min <= self.x[1] <= y_max):
            raise ValueError(
                f"start pose ({self.x[0]:.2f}, {self.x[1]:.2f}) lies outside the map "
                f"[{x_min:g}, {x_max:g}] x [{y_min:g}, {y_max:g}]"
            )
        self.x[2] = wrap(self.x[2])

    def apply(self, u: np.ndarray) -> np.ndarray:
        """Advance one ``dt`` with command ``u`` (clipped to the limits); return the new pose."""
        u_ok, was_clipped = clip_control(u, self.limits)
        self.clipped += was_clipped
        nxt = step(self.x, u_ok, self.limits.dt)
        x_min, x_max, y_min, y_max = self.bounds
        m = self._margin
        px = min(max(nxt[0], x_min + m), x_max - m)
        py = min(max(nxt[1], y_min + m), y_max - m)
        if px != nxt[0] or py != nxt[1]:
            self.boundary_hits += 1
        self.x = np.array([px, py, wrap(nxt[2])])
        return self.x.copy()


def reach_time_lower_bound(pose, centres, half_sides, v_max: float, omega_max: float) -> np.ndarray:
    """Lower bound [s] on the time forward flight needs to enter each axis-aligned square region.

    ``pose`` = [x, y, theta] (or [x, y]: heading unknown, the bound is then d / v_max), ``centres``
    (N, 2) and ``half_sides`` (N,) the squares (HasReached's, Sec. III), ``v_max`` and
    ``omega_max`` the limits of Tab. I.  Forward flight: surge v in [0, v_max] along the heading,
    no sway, yaw rate |omega| <= omega_max - the FLS and FLC look ahead, so a search vehicle flies
    where it looks (with sway the bare bound would be d / v_max, which this bound never undercuts).

    **The bound** (issue 26; no free factor).  With d the distance to the square and phi the
    smallest angle between the heading and a direction into it, the progress towards any point q
    of the square after time T is at most v_max int_0^T max(0, cos(max(0, phi - omega_max t))) dt,
    because the heading can turn by at most omega_max t; it must reach ||q - p|| >= d.  Inverting
    (phi' = min(phi, pi/2), s = sin phi', k = d omega_max / v_max):

        T = (phi - asin(s - k)) / omega_max                     if k <= s   (arrives while turning)
        T = phi / omega_max + d / v_max - s / omega_max         otherwise   (turned, then straight)

    T grows with d and with phi, so (d, phi) of the nearest point and of the best-aligned corner
    bound every point of the square.  It holds for the Euler steps of :func:`step` too: a step
    moves along the heading at its start, which the continuous bound already allows.  Both
    Dubins-like manoeuvres (turn on the spot, or an arc at the minimum radius v_max / omega_max,
    then straight) take at least T; 0 inside the square.  Vectorised over the N regions.
    """
    p = np.asarray(pose, dtype=np.float64).ravel()
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    h = np.asarray(half_sides, dtype=np.float64).ravel()
    rel = c - p[None, :2]
    gap = np.maximum(np.abs(rel) - h[:, None], 0.0)
    d = np.hypot(gap[:, 0], gap[:, 1])
    if p.shape[0] < 3:
        return d / v_max
    # the directions into a square (p outside it) span an arc narrower than pi whose ends are corner
    # directions; the heading lies inside the arc iff the corner angles relative to it straddle 0
    # without straddling the +-pi cut (then their spread would exceed pi)
    corners = rel[:, None, :] + h[:, None, None] * np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])
    rel_angle = np.mod(np.arctan2(corners[..., 1], corners[..., 0]) - p[2] + np.pi, 2.0 * np.pi) - np.pi
    lo, hi = rel_angle.min(axis=1), rel_angle.max(axis=1)
    ahead = (lo <= 0.0) & (hi >= 0.0) & (hi - lo < np.pi)
    phi = np.where(ahead, 0.0, np.abs(rel_angle).min(axis=1))
    s = np.sin(np.minimum(phi, 0.5 * np.pi))
    k = d * omega_max / v_max
    turning = k <= s
    t_turning = (phi - np.arcsin(np.clip(s - k, -1.0, 1.0))) / omega_max
    t_straight = (phi - s) / omega_max + d / v_max
    return np.where(d > 0.0, np.where(turning, t_turning, t_straight), 0.0)
