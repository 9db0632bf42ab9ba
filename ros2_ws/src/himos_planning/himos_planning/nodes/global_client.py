"""The local planner node's client of the global planner service /himos/plan_global (Alg. 1's
event-triggered call, Sec. III): HimosPlanner's global backend in the node graph."""
from __future__ import annotations

import threading
import time

import numpy as np
from geometry_msgs.msg import Point

from himos_core.planner_api import Directive, PlanStats
from himos_core.ros.convert import MessageError, to_pose, to_time
from himos_msgs.srv import PlanGlobal
from himos_planning.nodes.convert import directive_from_msg

# s without an answer before the same request is sent again.  Fast DDS can drop the first reply
# of a new client (ros2/rmw_fastrtps#704: "failed to send response (timeout)"); the global
# planner answers a repeated request from its cache, so a resend never plans twice.  A global
# call takes < 0.4 s, so 2 s is not a slow solve.
RESEND_AFTER = 2.0


def unavailable_directive(pose: np.ndarray) -> Directive:
    """Stands in when the global planner cannot be reached: behaves like 'exhausted'."""
    return Directive.none_left(pose, PlanStats.unsolved())


class ServiceGlobal:
    """Global backend of HimosPlanner that calls /himos/plan_global and waits for the answer."""

    def __init__(self, node, timeout: float):          # node: the local planner node (its client, graph, logger)
        self.node = node
        self.timeout = timeout
        self.failures = 0
        self.resends = 0
        #: a fleet (issue 38): ``taken() -> (ids, factors)``, what the other vehicles are heading for
        self.taken = None

    def plan(self, pose: np.ndarray, belief, t_remaining: float, visits) -> Directive:
        req = PlanGlobal.Request()
        req.pose = to_pose(pose)
        req.t_remaining = float(t_remaining)
        req.belief_stamp = to_time(belief.t)
        req.visited_ids = [int(i) for i, _ in visits]
        req.visited_positions = [Point(x=float(xy[0]), y=float(xy[1])) for _, xy in visits]
        if self.taken is not None:
            ids, factors = self.taken()
            req.taken_ids = [int(i) for i in ids]
            req.taken_factors = [float(f) for f in factors]
        client = self.node.client
        self.node.graph.busy(f"waiting for /himos/plan_global (belief t = {belief.t:.1f} s)")
        if not client.wait_for_service(timeout_sec=self.timeout):
            return self._fail(pose, "service /himos/plan_global not available")
        deadline = time.monotonic() + self.timeout
        while True:
            done = threading.Event()
            future = client.call_async(req)
            future.add_done_callback(lambda _, d=done: d.set())
            left = deadline - time.monotonic()
            if done.wait(max(0.0, min(RESEND_AFTER, left))):
                break
            client.remove_pending_request(future)
            if left <= RESEND_AFTER:
                return self._fail(pose, f"no answer within {self.timeout:.0f} s")
            self.resends += 1
            self.node.get_logger().warning(
                f"no answer from /himos/plan_global within {RESEND_AFTER:.0f} s (belief t = {belief.t:.1f} s); "
                f"sending the same request again")
        reply = future.result()
        if reply is None or not reply.success:
            return self._fail(pose, reply.message if reply is not None else "no reply")
        try:
            return directive_from_msg(reply.directive)
        except MessageError as exc:
            return self._fail(pose, str(exc))

    def _fail(self, pose, why: str) -> Directive:
        self.failures += 1
        self.node.get_logger().error(f"global planner: {why}; continuing on information, retry in 20 s")
        return unavailable_directive(pose)
