"""Conversions between the planning core's data and himos_msgs / nav_msgs (lossless for decisions).

The belief travels as himos_msgs/BeliefState with the float32 log-odds and the history mask
verbatim, so a planner node reconstructs exactly the :class:`Belief` the batch runner holds.  A
directive travels as himos_msgs/GlobalDirective with float64 fields.
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path

from himos_core.params import Params
from himos_core.planner_api import Directive, PlanStats
from himos_core.ros.convert import (FRAME, MessageError, as_array, from_array, from_time, grid_from_info,
                                    map_info, to_pose, to_time)
from himos_core.sensors import flc_model, fls_model
from himos_core.world.grid import GridSpec
from himos_msgs.msg import BeliefState, GlobalDirective, GlobalSolveStats, LocalPlan
from himos_planning.belief import Belief

LEVELS = {"macro": GlobalDirective.LEVEL_MACRO, "micro": GlobalDirective.LEVEL_MICRO}
LEVEL_NAMES = {v: k for k, v in LEVELS.items()}


def belief_to_msg(belief: Belief) -> BeliefState:
    msg = BeliefState()
    msg.header.stamp = to_time(belief.t)
    msg.header.frame_id = FRAME
    msg.info = map_info(belief.grid, msg.header.stamp)
    msg.substrate_logodds = as_array(belief.l_s, np.float32)
    msg.coral_logodds = as_array(belief.l_c, np.float32)
    msg.dlc_covered = as_array(belief.dlc_covered, np.uint8)
    return msg


def belief_from_msg(msg: BeliefState, params: Params, grid: GridSpec | None = None) -> Belief:
    """Rebuild the belief; checks sizes against the map and that every log-odds is finite."""
    g = grid_from_info(msg.info)
    if grid is not None and g != grid:
        raise MessageError(f"belief grid {g.width}x{g.height} does not match the map {grid.width}x{grid.height}")
    l_s = from_array(msg.substrate_logodds, np.float32)
    l_c = from_array(msg.coral_logodds, np.float32)
    cov = from_array(msg.dlc_covered, np.uint8)
    if not (len(l_s) == len(l_c) == len(cov) == g.size):
        raise MessageError(f"belief layers have {len(l_s)}/{len(l_c)}/{len(cov)} cells, the map {g.size}")
    if not (np.all(np.isfinite(l_s)) and np.all(np.isfinite(l_c))):
        raise MessageError("belief log-odds contain non-finite values")
    belief = Belief(g, params.belief, fls_model(params), flc_model(params))
    belief.l_s[:] = l_s
    belief.l_c[:] = l_c
    belief.dlc_covered[:] = cov.astype(bool)
    belief.t = from_time(msg.header.stamp)
    return belief


def _point(xy) -> Point:
    return Point(x=float(xy[0]), y=float(xy[1]), z=0.0)


def directive_to_msg(d: Directive, t: float) -> GlobalDirective:
    msg = GlobalDirective()
    msg.header.stamp = to_time(t)
    msg.header.frame_id = FRAME
    msg.exhausted = bool(d.exhausted)
    msg.v_next = _point(d.v_next)
    msg.v_next_id = int(d.v_next_id)
    msg.v_next_level = LEVELS.get(d.v_next_level, GlobalDirective.LEVEL_MACRO)
    msg.v_next_half_size = float(d.v_next_half_size)
    msg.reach_radius = float(d.reach_radius)
    msg.over_budget = bool(d.over_budget)
    msg.t_local = float(d.t_local)
    msg.route = [_point(p) for p in np.asarray(d.route).reshape(-1, 2)]
    msg.route_ids = [int(i) for i in d.route_ids]
    s = d.stats
    msg.stats = GlobalSolveStats(solve_time=s.solve_time, gp_time=s.gp_time, op_time=s.op_time,
                                 n_nodes=s.n_nodes, n_macro=s.n_macro, n_micro=s.n_micro, n_visited=s.n_visited,
                                 d_rem=s.d_rem, route_reward=s.route_reward, route_length=s.route_length,
                                 iterations=s.iterations)
    return msg


def directive_from_msg(msg: GlobalDirective) -> Directive:
    s = msg.stats
    values = [msg.v_next.x, msg.v_next.y, msg.t_local, msg.reach_radius]
    if not all(math.isfinite(v) for v in values) or msg.t_local < 0:
        raise MessageError(f"directive has invalid numbers {values}")
    stats = PlanStats(solve_time=s.solve_time, gp_time=s.gp_time, op_time=s.op_time, graph_time=0.0,
                      n_nodes=s.n_nodes, n_macro=s.n_macro, n_micro=s.n_micro, n_visited=s.n_visited,
                      n_candidates=0, n_split=0, d_rem=s.d_rem, route_reward=s.route_reward,
                      route_length=s.route_length, iterations=s.iterations)
    return Directive(exhausted=msg.exhausted, v_next=np.array([msg.v_next.x, msg.v_next.y]),
                     v_next_id=msg.v_next_id, v_next_level=LEVEL_NAMES.get(msg.v_next_level, "macro"),
                     v_next_half_size=msg.v_next_half_size, t_local=msg.t_local,
                     route=np.array([[p.x, p.y] for p in msg.route]).reshape(-1, 2),
                     route_ids=np.array(list(msg.route_ids), dtype=int), stats=stats,
                     over_budget=msg.over_budget, reach_radius=msg.reach_radius)


def local_plan_to_msgs(plan, t: float, n_exec: int, dt: float) -> tuple[LocalPlan, Path]:
    msg = LocalPlan()
    msg.header.stamp = to_time(t)
    msg.header.frame_id = FRAME
    msg.dt = dt
    msg.x = as_array(plan.x[:, 0], np.float64)
    msg.y = as_array(plan.x[:, 1], np.float64)
    msg.yaw = as_array(plan.x[:, 2], np.float64)
    msg.v_x = as_array(plan.u[:, 0], np.float64)
    msg.v_y = as_array(plan.u[:, 1], np.float64)
    msg.omega = as_array(plan.u[:, 2], np.float64)
    msg.n_exec = n_exec
    msg.status = int(plan.status)
    msg.solver_status = str(plan.solver_status)
    msg.solve_time = float(plan.solve_time)
    msg.iterations = int(plan.iterations)
    msg.cost = float(plan.cost) if math.isfinite(plan.cost) else float("nan")
    msg.degraded = bool(getattr(plan, "degraded", False))
    path = Path()
    path.header = msg.header
    for k, x in enumerate(plan.x):
        ps = PoseStamped()
        ps.header.stamp = to_time(t + k * dt)
        ps.header.frame_id = FRAME
        ps.pose = to_pose(x)
        path.poses.append(ps)
    return msg, path
