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
from himos_msgs.msg import BeliefState, FleetHeard, FleetIntent, GlobalDirective, GlobalSolveStats, LocalPlan
from himos_planning.belief import Belief
from himos_planning.fleet import Intent, KnownIntent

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


class _IntentDirective:
    """What an intent says of a vehicle's directive: all :func:`himos_planning.fleet.taken_from` reads."""

    __slots__ = ("exhausted", "v_next_id", "route_ids")

    def __init__(self, exhausted: bool, v_next_id: int, route_ids: np.ndarray) -> None:
        self.exhausted, self.v_next_id, self.route_ids = exhausted, v_next_id, route_ids


def intent_to_msg(intent: Intent) -> FleetIntent:
    """A fleet vehicle's :class:`Intent` as himos_msgs/FleetIntent (float64: lossless)."""
    msg = FleetIntent()
    msg.header.stamp = to_time(intent.t)
    msg.header.frame_id = FRAME
    msg.vehicle = int(intent.vehicle)
    d = intent.directive
    msg.has_directive = d is not None
    if d is not None:
        msg.exhausted = bool(d.exhausted)
        msg.v_next_id = int(d.v_next_id)
        msg.route_ids = as_array(np.asarray(d.route_ids).ravel(), np.int32)
    msg.has_plan = intent.plan_xy is not None
    if intent.plan_xy is not None:
        msg.plan_t = float(intent.plan_t)
        msg.plan_x = as_array(intent.plan_xy[:, 0], np.float64)
        msg.plan_y = as_array(intent.plan_xy[:, 1], np.float64)
    msg.new_visit_ids = as_array(np.array([int(i) for i, _ in intent.new_visits], dtype=np.int32), np.int32)
    msg.new_visit_positions = [Point(x=float(xy[0]), y=float(xy[1])) for _, xy in intent.new_visits]
    return msg


def intent_from_msg(msg: FleetIntent) -> Intent:
    """The :class:`Intent` of a FleetIntent; MessageError for lists that do not pair or a non-finite plan."""
    t = from_time(msg.header.stamp)
    d = _IntentDirective(bool(msg.exhausted), int(msg.v_next_id), np.array(list(msg.route_ids), dtype=np.int64)) \
        if msg.has_directive else None
    plan_t, plan_xy = None, None
    if msg.has_plan:
        x, y = from_array(msg.plan_x, np.float64), from_array(msg.plan_y, np.float64)
        if x.size != y.size or x.size == 0:
            raise MessageError(f"intent of vehicle {msg.vehicle}: plan_x has {x.size} states, plan_y {y.size}")
        plan_xy = np.stack([x, y], axis=1)
        if not (np.all(np.isfinite(plan_xy)) and math.isfinite(msg.plan_t)):
            raise MessageError(f"intent of vehicle {msg.vehicle}: the plan is not finite")
        plan_t = float(msg.plan_t)
    if len(msg.new_visit_ids) != len(msg.new_visit_positions):
        raise MessageError(f"intent of vehicle {msg.vehicle}: {len(msg.new_visit_ids)} visit ids but "
                           f"{len(msg.new_visit_positions)} positions")
    visits = tuple((int(i), np.array([p.x, p.y], dtype=float)) for i, p in zip(msg.new_visit_ids, msg.new_visit_positions))
    return Intent(int(msg.vehicle), t, d, plan_t, plan_xy, visits)


def heard_to_msg(t: float, receiver: int, known: dict) -> FleetHeard:
    """What vehicle ``receiver`` has heard by step ``t`` (``known``: vehicle -> :class:`KnownIntent`,
    FleetLink.known[receiver]) as himos_msgs/FleetHeard (float64 positions and times: lossless)."""
    msg = FleetHeard()
    msg.header.stamp = to_time(t)
    msg.header.frame_id = FRAME
    msg.receiver = int(receiver)
    order = sorted(known)
    msg.vehicle = [int(j) for j in order]
    msg.sent_t = [float(known[j].sent_t) for j in order]
    msg.exhausted = [bool(known[j].exhausted) for j in order]
    msg.v_next_id = [int(known[j].v_next_id) for j in order]
    msg.x = [float(known[j].xy[0]) for j in order]
    msg.y = [float(known[j].xy[1]) for j in order]
    routes = [np.asarray(known[j].route_ids, dtype=np.int64).ravel() for j in order]
    msg.route_len = [int(r.size) for r in routes]
    msg.route_ids = as_array(np.concatenate(routes) if routes else np.zeros(0, np.int64), np.int32)
    return msg


def heard_from_msg(msg: FleetHeard) -> tuple[float, int, dict]:
    """(t, receiver, {vehicle: KnownIntent}) of a FleetHeard; MessageError for arrays that do not
    pair, route lengths that do not add up, a repeated or the receiver's own vehicle, or a
    non-finite position or time."""
    n = len(msg.vehicle)
    lengths = {name: len(getattr(msg, name)) for name in ("sent_t", "exhausted", "v_next_id", "x", "y", "route_len")}
    if any(m != n for m in lengths.values()):
        raise MessageError(f"heard by vehicle {msg.receiver}: {n} vehicles but "
                           + ", ".join(f"{m} {name}" for name, m in lengths.items() if m != n))
    route_len = [int(m) for m in msg.route_len]
    if sum(route_len) != len(msg.route_ids):
        raise MessageError(f"heard by vehicle {msg.receiver}: route lengths add up to {sum(route_len)}, "
                           f"but there are {len(msg.route_ids)} route ids")
    vehicles = [int(j) for j in msg.vehicle]
    if len(set(vehicles)) != n or msg.receiver in vehicles:
        raise MessageError(f"heard by vehicle {msg.receiver}: vehicles {vehicles} repeat one or name the receiver")
    sent_t = from_array(msg.sent_t, np.float64)
    xy = np.stack([from_array(msg.x, np.float64), from_array(msg.y, np.float64)], axis=1) if n else np.zeros((0, 2))
    if not (np.all(np.isfinite(sent_t)) and np.all(np.isfinite(xy))):
        raise MessageError(f"heard by vehicle {msg.receiver}: a position or time is not finite")
    ids = np.array(list(msg.route_ids), dtype=np.int64)
    ends = np.cumsum([0] + route_len)
    known = {j: KnownIntent(bool(msg.exhausted[i]), int(msg.v_next_id[i]), ids[ends[i]:ends[i + 1]].copy(),
                            xy[i].copy(), float(sent_t[i]))
             for i, j in enumerate(vehicles)}
    return from_time(msg.header.stamp), int(msg.receiver), known
