"""The local planner node's RViz markers (``/himos/markers``): what one planning step looks like."""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from himos_core.planner_api import HierarchicalPlanner
from himos_core.ros.convert import BASE_FRAME, FRAME, to_time


def _color(r, g, b, a=1.0) -> ColorRGBA:
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


def planner_markers(t: float, pose: np.ndarray, planner, sensors, frame_of) -> MarkerArray:
    """RViz markers of one local planner step: the FLS and FLC sectors and the DLC footprint in the
    vehicle's own frames (``frame_of(name)``: REP-105, per vehicle in a fleet), the global route and
    v_next of the latest directive, and the local planner's candidate cells (Sec. V)."""
    stamp = to_time(t)
    out = MarkerArray()

    def marker(mid: int, ns: str, kind: int, color: ColorRGBA, width: float = 0.05, frame: str = FRAME) -> Marker:
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = frame
        m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = width
        m.color = color
        return m

    # The sensor footprints in their own frames (TF places them at the pose of the stamp).
    s = sensors
    for mid, (ns, sensor, col) in enumerate([("fls_sector", s.fls, _color(0.2, 0.6, 1.0, 0.8)),
                                             ("flc_sector", s.flc, _color(1.0, 0.85, 0.1, 0.9))]):
        m = marker(mid, ns, Marker.LINE_STRIP, col, frame=frame_of(ns.split("_")[0]))
        angles = np.linspace(-sensor.half_fov, sensor.half_fov, 16)
        pts = [(0.0, 0.0)] + [(sensor.range * math.cos(a), sensor.range * math.sin(a)) for a in angles] + [(0.0, 0.0)]
        m.points = [Point(x=float(x), y=float(y)) for x, y in pts]
        out.markers.append(m)
    m = marker(2, "dlc_footprint", Marker.LINE_STRIP, _color(0.1, 0.3, 1.0), frame=frame_of(BASE_FRAME))
    h = s.dlc.side / 2
    m.points = [Point(x=a, y=b) for a, b in [(h, h), (-h, h), (-h, -h), (h, -h), (h, h)]]
    out.markers.append(m)
    directives = planner.directives if isinstance(planner, HierarchicalPlanner) else []
    if directives:
        d = directives[-1][1]
        route = marker(3, "global_route", Marker.LINE_STRIP, _color(0.9, 0.1, 0.1, 0.8), 0.08)
        pts = [pose[:2]] + ([] if d.exhausted else [d.v_next]) + list(np.asarray(d.route).reshape(-1, 2))
        route.points = [Point(x=float(p[0]), y=float(p[1])) for p in pts]
        out.markers.append(route)
        if not d.exhausted:
            star = marker(4, "v_next", Marker.SPHERE, _color(1.0, 0.0, 0.0), 0.6)
            star.pose.position.x, star.pose.position.y = float(d.v_next[0]), float(d.v_next[1])
            out.markers.append(star)
    local = planner.local if isinstance(planner, HierarchicalPlanner) else None
    snap = local.last_snapshot if local is not None else None
    if snap is not None:
        cand = marker(5, "candidates", Marker.POINTS, _color(0.0, 1.0, 1.0), 0.2)
        cand.points = [Point(x=float(x), y=float(y)) for x, y in snap.cand_xy]
        out.markers.append(cand)
    return out
