"""``global_planner``: the event-triggered global planner (Alg. 1) as the service /himos/plan_global.

Request: vehicle pose, remaining time T_rem, the regions reached so far (ids and positions), the
stamp of the belief update to plan on, and in a fleet the regions the other vehicles are heading
for with their reward factors (issue 38, sequential allocation: himos_planning/fleet.py); response: the directive (v_next, T_local, route,
statistics), a success flag and a message.  The belief arrives on /himos/belief/state; the node
keeps the ``KEEP`` latest updates and plans on the one the request names, so the directive is
computed on exactly the belief the caller saw (lockstep runs equal batch runs).  A request naming
a kept stamp is served without waiting.  Only a stamp newer than every kept one is waited for (it
may still be on its way), up to ``belief_wait`` seconds and no longer than until a newer belief
arrives instead.  Beliefs arrive in order, so any other stamp never will, and is rejected at once
with success = false; for a stamp older than the oldest kept one (a stale request, e.g. t = 0 late
in the mission) the message names it and the oldest kept stamp.  The service answers one request
at a time, so a burst of malformed or stale requests delays a good one only by the time it takes
to reject them; its request queue holds 50 (the default 10 would let a burst push a good request
out unanswered).

The node's state is the multi-resolution graph and the visited set.  Both are rebuilt after a
restart: the graph from the belief (a region splits once its uncertainty is low, so a new node
splits the same regions), the visited set from the request, which always carries the full list.

A request equal to the last one answered (same pose, T_rem, belief stamp and visits: the local
planner's resend after a lost reply) gets the same answer again from a one-entry cache, and is not
planned twice: a second plan would draw new random numbers, and lockstep runs would no longer
equal batch runs.

A request with a non-finite pose, a negative or non-finite T_rem, or ids/positions of different
lengths is answered with success = false and the reason; the planner state is not touched.

/diagnostics: requests served and rejected, the last solve time and the graph's active nodes
(himos_core/health.py).
"""
from __future__ import annotations

import math
import sys
import threading
import time
from collections import OrderedDict

import numpy as np

from himos_core.ros.params import declare_params
from himos_core.ros import topics as T
from himos_core.ros.common import HimosNode, LATEST, RELIABLE, BackgroundSpin, resolve_map_path, run_node
from himos_core.ros.convert import MessageError, from_pose, from_time
from himos_core.health import Health, Recent
from himos_core.ros.diagnostics import NodeDiagnostics
from himos_core.ros.lockstep import GraphMember, fleet_member
from himos_core.world.map_io import load_map
from himos_msgs.msg import BeliefState, GlobalDirective
from himos_msgs.srv import PlanGlobal
from himos_planning.global_planner import GlobalPlanner
from himos_planning.hierarchy import serve_plan
from himos_planning.nodes.convert import belief_from_msg, directive_to_msg

KEEP = 8


class GlobalPlannerNode(HimosNode):
    def __init__(self, **kwargs):
        super().__init__("global_planner", **kwargs)
        self.declare_parameter("map", "easy_01")
        self.declare_parameter("params_file", "")
        self.declare_parameter("seed", 0)
        self.declare_parameter("belief_wait", 10.0)
        self.declare_parameter("vehicle_index", -1)   # a fleet's vehicle (issue 38): its graph name is auv0/global_planner
        self.params = declare_params(self, ("world", "vehicle", "sensors", "belief", "global_planner"))
        self.grid = load_map(resolve_map_path(self.get_parameter("map").value)).grid
        self.planner = GlobalPlanner(self.grid, self.params, seed=int(self.get_parameter("seed").value))
        self.belief_wait = float(self.get_parameter("belief_wait").value)
        self._beliefs: OrderedDict[float, BeliefState] = OrderedDict()
        self._arrived = threading.Condition()
        self.calls = 0
        # A request may wait for the belief it names, so beliefs arrive on a helper node with an
        # executor of its own (common.BackgroundSpin says why not a multi-threaded executor).
        self._belief_spin = BackgroundSpin(self.helper_node("global_planner_belief"))
        self._belief_spin.node.create_subscription(BeliefState, T.BELIEF_STATE.rel, self.on_belief, LATEST)
        # A deep request queue: with the services' default depth of 10, a burst of bad requests
        # would push a good one out unanswered.
        self.create_service(PlanGlobal, T.PLAN_GLOBAL.rel, self.on_request, qos_profile=RELIABLE)
        member, nm = fleet_member(self) if int(self.get_parameter("vehicle_index").value) >= 0 else \
            (None, lambda topic: topic.name)
        self.graph = GraphMember(self, [nm(T.BELIEF_STATE), nm(T.PLAN_GLOBAL)], {}, name=member)
        self.rejected = 0
        self._rejected_recent = Recent()
        self.last_solve_s: float | None = None
        self.last_nodes: int | None = None
        self._last_answer: tuple[tuple, GlobalDirective, str] | None = None   # (request key, directive, message)
        self.repeated = 0
        self.taken_requests = 0          # a fleet: requests that carried the other vehicles' intents
        self.diagnostics = NodeDiagnostics(self, self.health)
        self.get_logger().info("ready: /himos/plan_global")

    def health(self) -> Health:
        h = Health("global_planner")
        h.value("calls", self.calls)
        h.check("last_solve_s", self.last_solve_s, "last solve [s]")
        h.value("active_nodes", self.last_nodes if self.last_nodes is not None else "n/a")
        h.value("beliefs_kept", len(self._beliefs))
        h.value("rejected", self.rejected)
        h.value("repeated_requests", self.repeated)
        h.value("fleet_requests", self.taken_requests)
        h.check("rejected_recent", self._rejected_recent.count(), "rejected requests in 10 s")
        return h

    def destroy_node(self) -> None:
        self._belief_spin.stop()
        super().destroy_node()

    def on_belief(self, msg: BeliefState) -> None:
        with self._arrived:
            self._beliefs[from_time(msg.header.stamp)] = msg
            while len(self._beliefs) > KEEP:
                self._beliefs.popitem(last=False)
            self._arrived.notify_all()

    def _belief_for(self, stamp) -> BeliefState:
        """The kept belief stamped ``stamp`` (module docstring); MessageError if there is none."""
        wanted = from_time(stamp)

        def passed() -> bool:       # a newer belief is kept: the wanted one will never arrive
            return bool(self._beliefs) and max(self._beliefs) > wanted

        with self._arrived:
            if wanted not in self._beliefs and not passed():
                self._arrived.wait_for(lambda: wanted in self._beliefs or passed(), timeout=self.belief_wait)
            if wanted in self._beliefs:
                return self._beliefs[wanted]
            if not self._beliefs:
                raise MessageError(f"no belief for t = {wanted:g} s within {self.belief_wait:.0f} s "
                                   f"(none has arrived)")
            oldest, newest = min(self._beliefs), max(self._beliefs)
        if wanted < oldest:
            raise MessageError(f"belief t = {wanted:g} s is older than the oldest kept belief, "
                               f"t = {oldest:g} s (the {KEEP} latest are kept)")
        if wanted < newest:
            raise MessageError(f"no belief for t = {wanted:g} s: kept are t = {oldest:g} .. {newest:g} s")
        raise MessageError(f"no belief for t = {wanted:g} s within {self.belief_wait:.0f} s "
                           f"(newest kept: t = {newest:g} s)")

    def on_request(self, request: PlanGlobal.Request, response: PlanGlobal.Response):
        try:
            pose = from_pose(request.pose)
            t_rem = request.t_remaining
            if not (math.isfinite(t_rem) and t_rem >= 0):
                raise MessageError(f"t_remaining must be a finite number >= 0, got {t_rem}")
            if len(request.visited_ids) != len(request.visited_positions):
                raise MessageError(f"{len(request.visited_ids)} visited ids but "
                                   f"{len(request.visited_positions)} positions")
            visits = [(int(i), np.array([p.x, p.y])) for i, p in zip(request.visited_ids, request.visited_positions)]
            for _, xy in visits:
                if not np.all(np.isfinite(xy)):
                    raise MessageError("a visited position is not finite")
            taken = taken_of(request)
            key = request_key(pose, t_rem, request)
            if self._last_answer is not None and self._last_answer[0] == key:
                self.repeated += 1
                self.get_logger().info(f"repeated request (belief t = {from_time(request.belief_stamp):g} s): "
                                       f"the same answer again, not planned twice")
                response.success, response.directive, response.message = True, *self._last_answer[1:]
                return response
            belief_msg = self._belief_for(request.belief_stamp)
            belief = belief_from_msg(belief_msg, self.params, self.grid)
            t0 = time.perf_counter()
            # a fleet's other vehicles' intents (issue 38), given with every request; none for a lone vehicle
            self.planner.taken = (lambda: taken) if taken[0].size else None
            self.taken_requests += bool(taken[0].size)
            directive = serve_plan(self.planner, pose, belief, t_rem, visits)
            self.last_solve_s = time.perf_counter() - t0
            self.last_nodes = int(directive.stats.n_nodes)
        except (MessageError, ValueError) as exc:
            self.rejected += 1
            self._rejected_recent.add()
            self.get_logger().warning(f"rejected request: {exc}")
            response.success = False
            response.message = str(exc)
            return response
        self.calls += 1
        response.success = True
        response.directive = directive_to_msg(directive, belief.t)
        response.message = ("exhausted: no reward left" if directive.exhausted else
                            f"v_next {directive.v_next_id} ({directive.v_next_level}), "
                            f"T_local {directive.t_local:.1f} s, {directive.stats.n_nodes} nodes")
        self._last_answer = (key, response.directive, response.message)
        return response


def taken_of(request: PlanGlobal.Request) -> tuple[np.ndarray, np.ndarray]:
    """The request's taken regions and their reward factors (himos_planning/fleet.py); MessageError
    for lists of different lengths or a factor outside [0, 1]."""
    ids = np.asarray(request.taken_ids, dtype=np.int64)
    factors = np.asarray(request.taken_factors, dtype=np.float64)
    if ids.size != factors.size:
        raise MessageError(f"{ids.size} taken ids but {factors.size} taken factors")
    if not np.all((factors >= 0) & (factors <= 1)):
        raise MessageError("a taken factor is outside [0, 1] (or not finite)")
    return ids, factors


def request_key(pose: np.ndarray, t_rem: float, request: PlanGlobal.Request) -> tuple:
    """What makes two PlanGlobal requests the same question (the stamp as sent, not rounded)."""
    stamp = request.belief_stamp
    return (tuple(float(v) for v in pose), float(t_rem), (stamp.sec, stamp.nanosec),
            tuple(int(i) for i in request.visited_ids),
            tuple((float(p.x), float(p.y)) for p in request.visited_positions),
            tuple(int(i) for i in request.taken_ids), tuple(float(f) for f in request.taken_factors))


def main(args=None) -> int:
    return run_node(GlobalPlannerNode, "global_planner", args)


if __name__ == "__main__":
    sys.exit(main())
