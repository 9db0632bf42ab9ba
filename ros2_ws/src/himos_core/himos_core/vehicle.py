"""SE(2) holonomic vehicle at fixed altitude (HIMoS Sec. II, Tab. I).

State ``x = [x, y, theta]`` in the map frame; body-frame control ``u = [v_x, v_y, omega]``
(surge, sway, yaw rate).  :func:`step` is the discrete kinematics ``x_{t+1} = f(x_t, u_t, dt)``
shared with the local planner's NLP, so the plan and the simulated motion agree exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from himos_core.params import VehicleParams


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
