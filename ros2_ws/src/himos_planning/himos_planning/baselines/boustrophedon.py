"""Boustrophedon (lawnmower) coverage baseline (HIMoS Sec. VI).

Lanes run east-west, spaced by the DLC footprint width so that consecutive passes of the
footprint tile the seabed without gaps; they are inset by half a footprint from the map edges.
The sweep starts on the lane nearest the start pose, runs to its far end, and proceeds towards
the side with more lanes; when that side is done it sweeps the rest, and when every lane is
done it sweeps them again in reverse.  The vehicle moves straight at v_max between waypoints
(holonomic, so the lane change is a sideways step) while its heading turns towards the
direction of travel at most omega_max: every command is inside the limits of Tab. I.
"""
from __future__ import annotations

import math

import numpy as np

from himos_core.planner_api import MissionContext, PlannerTimings
from himos_core.vehicle import wrap


def lane_waypoints(extent: tuple[float, float, float, float], spacing: float, start: np.ndarray) -> np.ndarray:
    """Waypoints (N x 2) of the sweep from ``start`` (see module docstring)."""
    x_min, x_max, y_min, y_max = extent
    inset = spacing / 2.0
    n_lanes = max(1, int(math.floor((y_max - y_min - 2 * inset) / spacing + 1e-9)) + 1)
    lanes_y = y_min + inset + spacing * np.arange(n_lanes)
    lanes_y = lanes_y[lanes_y <= y_max - inset + 1e-9]
    k0 = int(np.argmin(np.abs(lanes_y - start[1])))
    up = list(range(k0 + 1, len(lanes_y)))
    down = list(range(k0 - 1, -1, -1))
    order = [k0] + (up + down if len(up) >= len(down) else down + up)
    xs = (x_min + inset, x_max - inset)
    # First pass runs towards the end of lane k0 farther from the start.
    end = 1 if abs(xs[1] - start[0]) >= abs(xs[0] - start[0]) else 0
    points = []
    for k in order:
        points.append((xs[1 - end], lanes_y[k]) if points else (float(start[0]), lanes_y[k]))
        points.append((xs[end], lanes_y[k]))
        end = 1 - end
    return np.asarray(points, dtype=float)


class Boustrophedon:
    name = "boustrophedon"
    needs_ground_truth = False
    uses_budget = False     # its controls never read the mission budget (see Planner.uses_budget)

    def __init__(self, area: tuple[float, float, float, float] | None = None) -> None:
        """``area`` (x_min, x_max, y_min, y_max): sweep only this part of the map (a fleet's split
        map, issue 38); None: the whole map."""
        self.timings = PlannerTimings()
        self._points = np.zeros((0, 2))
        self._i = 0
        self.area = None if area is None else tuple(float(v) for v in area)

    def reset(self, ctx: MissionContext) -> None:
        self._v_max = ctx.params.vehicle.v_max
        self._omega_max = ctx.params.vehicle.omega_max
        self._dt = ctx.params.vehicle.dt
        self._points = lane_waypoints(self.area or ctx.grid.extent, ctx.params.sensors.dlc.side, ctx.start)
        self._i = 0
        self.timings = PlannerTimings()

    def control(self, t: float, pose: np.ndarray, belief) -> np.ndarray:
        # Skip waypoints already reached (within 1 mm).
        while True:
            target = self._points[self._i]
            delta = target - pose[:2]
            dist = math.hypot(delta[0], delta[1])
            if dist > 1e-3:
                break
            self._i += 1
            if self._i == len(self._points):  # every lane swept: sweep back
                self._points = self._points[::-1].copy()
                self._i = 1
        speed = min(self._v_max, dist / self._dt)  # land exactly on the waypoint
        heading_err = wrap(math.atan2(delta[1], delta[0]) - pose[2])
        omega = max(-self._omega_max, min(self._omega_max, heading_err / self._dt))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        vx_w, vy_w = speed * delta[0] / dist, speed * delta[1] / dist
        return np.array([c * vx_w + s * vy_w, -s * vx_w + c * vy_w, omega])
