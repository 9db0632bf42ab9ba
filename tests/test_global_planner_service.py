"""The global planner's service is not held up by bad requests: malformed and stale ones are
answered at once, so a good request behind a burst of them waits for no more than one solve."""
from __future__ import annotations

import threading
import time

import pytest

from himos_core.ros import topics as T

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")

KEPT = [10.0 + 0.5 * k for k in range(8)]            # the KEEP = 8 latest beliefs: t = 10.0 .. 13.5
PUBLISHED = [9.0, 9.5] + KEPT                       # 9.0 and 9.5 arrive, then drop out of the node's store


def _request(stamp: float, t_remaining: float = 100.0, ids=(), positions=(), x: float = 3.0):
    from geometry_msgs.msg import Point

    from himos_core.ros.convert import to_time
    from himos_msgs.srv import PlanGlobal

    req = PlanGlobal.Request(t_remaining=t_remaining, belief_stamp=to_time(stamp))
    req.pose.position.x, req.pose.position.y = x, 3.0
    req.pose.orientation.w = 1.0
    req.visited_ids = list(ids)
    req.visited_positions = [Point(x=float(px), y=float(py)) for px, py in positions]
    return req


def _spin_until(ex, done, seconds: float) -> float:
    """Spin until ``done()`` or ``seconds`` have passed; the time it took."""
    t0 = time.monotonic()
    while not done() and time.monotonic() - t0 < seconds:
        ex.spin_once(timeout_sec=0.05)
    return time.monotonic() - t0


def _easy_01_belief():
    """The parameter file, easy_01's grid (the map both nodes load) and a prior belief on it."""
    from himos_core.params import load_params
    from himos_core.sensors import flc_model, fls_model
    from himos_core.world.catalogue import resolve_map_path
    from himos_core.world.map_io import load_map
    from himos_planning.belief import Belief

    params = load_params()
    grid = load_map(resolve_map_path("easy_01")).grid
    return params, grid, Belief(grid, params.belief, fls_model(params), flc_model(params))


@pytest.mark.slow
@pytest.mark.timeout(90)
def test_a_burst_of_malformed_and_stale_requests_does_not_hold_up_a_good_one():
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from himos_core.ros.common import LATEST, RELIABLE
    from himos_msgs.msg import BeliefState
    from himos_msgs.srv import PlanGlobal
    from himos_planning.nodes.convert import belief_to_msg
    from himos_planning.nodes.global_planner_node import GlobalPlannerNode

    params, grid, belief = _easy_01_belief()
    context = rclpy.context.Context()
    rclpy.init(context=context)
    nodes = []
    try:
        gp = GlobalPlannerNode(context=context, parameter_overrides=[Parameter("map", value="easy_01"),
                                                                     Parameter("belief_wait", value=10.0)])
        client_node = Node("tester", context=context)
        nodes = [gp, client_node]
        ex = SingleThreadedExecutor(context=context)
        for n in nodes:
            ex.add_node(n)
        pub = client_node.create_publisher(BeliefState, T.BELIEF_STATE.name, LATEST)
        cli = client_node.create_client(PlanGlobal, T.PLAN_GLOBAL.name, qos_profile=RELIABLE)  # 21 replies

        def publish(t: float) -> None:
            belief.t = t
            pub.publish(belief_to_msg(belief))

        def kept() -> list[float]:
            with gp._arrived:
                return sorted(gp._beliefs)

        for t in PUBLISHED:
            publish(t)
        _spin_until(ex, lambda: kept() == KEPT, 20)
        assert kept() == KEPT
        assert cli.wait_for_service(timeout_sec=10)

        malformed = [_request(12.0, t_remaining=-5.0), _request(12.0, t_remaining=float("nan")),
                     _request(12.0, t_remaining=float("inf")), _request(12.0, t_remaining=-1e-3),
                     _request(12.0, ids=[1, 2], positions=[(1.0, 1.0)]),
                     _request(12.0, ids=[1], positions=[]), _request(12.0, ids=[], positions=[(1.0, 1.0)]),
                     _request(12.0, ids=[4], positions=[(float("nan"), 1.0)]),
                     _request(12.0, x=float("nan")), _request(12.0, x=float("inf"))]
        stale_stamps = [0.0, 0.0, 0.5, 1.0, 2.5, 5.0, 8.0, 9.0, 9.5, 9.999]
        bad = [cli.call_async(r) for r in malformed + [_request(t) for t in stale_stamps]]
        good = cli.call_async(_request(KEPT[-1]))
        took = _spin_until(ex, good.done, 30)
        assert good.done(), "no reply to the good request within 30 s"
        _spin_until(ex, lambda: all(f.done() for f in bad), 10)

        replies = [f.result() for f in bad]
        assert all(r is not None and not r.success and r.message for r in replies)
        assert all("t_remaining" in r.message for r in replies[:4])
        assert all("visited ids" in r.message for r in replies[4:7])
        assert "visited position is not finite" in replies[7].message
        assert all("pose has non-finite values" in r.message for r in replies[8:10])
        for r, t in zip(replies[len(malformed):], stale_stamps):
            assert f"belief t = {t:g} s is older than the oldest kept belief, t = 10 s" in r.message, r.message
        reply = good.result()
        assert reply.success, reply.message
        assert (reply.directive.header.stamp.sec, reply.directive.header.stamp.nanosec) == (13, 500_000_000)
        # One solve, not ten 10 s waits for beliefs that never come (the margin allows a loaded machine).
        assert took < 5.0, f"the good request was answered after {took:.1f} s"
        assert gp.calls == 1                       # only the good request was planned

        # A stamp between kept ones that never arrived: rejected at once too.
        gap = cli.call_async(_request(12.3))
        assert _spin_until(ex, gap.done, 10) < 5.0
        assert not gap.result().success and "no belief for t = 12.3 s" in gap.result().message
        # A stamp newer than every kept one is waited for: it may still be on its way ...
        later = cli.call_async(_request(14.0))
        threading.Timer(0.5, publish, args=(14.0,)).start()
        assert _spin_until(ex, later.done, 10) < 5.0
        assert later.result().success, later.result().message
        # ... but not after a newer one has arrived instead.
        lost = cli.call_async(_request(14.2))
        threading.Timer(0.5, publish, args=(14.5,)).start()
        assert _spin_until(ex, lost.done, 10) < 5.0
        assert not lost.result().success and "no belief for t = 14.2 s" in lost.result().message
        assert gp.calls == 2
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.mark.timeout(90)
def test_a_reply_not_received_is_asked_again_and_answered_without_planning_twice():
    """The local planner resends a request left unanswered for RESEND_AFTER (a reply Fast DDS
    dropped, ros2/rmw_fastrtps#704); the global planner answers the repeat from its cache, so the
    directive is the one a single plan gives (lockstep runs stay equal to batch runs)."""
    from types import SimpleNamespace

    import numpy as np
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from himos_core.ros.common import LATEST, RELIABLE, BackgroundSpin
    from himos_msgs.msg import BeliefState
    from himos_msgs.srv import PlanGlobal
    from himos_planning.global_planner import GlobalPlanner
    from himos_planning.hierarchy import serve_plan
    from himos_planning.nodes.convert import belief_from_msg, belief_to_msg
    from himos_planning.nodes.global_planner_node import GlobalPlannerNode
    from himos_planning.nodes.global_client import RESEND_AFTER, ServiceGlobal

    class FirstReplyLate(GlobalPlannerNode):
        """Answers its first request only after the client has given up on it."""
        late = True

        def on_request(self, request, response):
            if self.late:
                self.late = False
                time.sleep(RESEND_AFTER + 1.0)
            return super().on_request(request, response)

    params, grid, belief = _easy_01_belief()
    context = rclpy.context.Context()
    rclpy.init(context=context)
    spins = []
    try:
        gp = FirstReplyLate(context=context, parameter_overrides=[Parameter("map", value="easy_01")])
        spins.append(BackgroundSpin(gp, owns_node=False))
        tester = BackgroundSpin(Node("tester", context=context))
        spins.append(tester)
        pub = tester.node.create_publisher(BeliefState, T.BELIEF_STATE.name, LATEST)
        cli = tester.node.create_client(PlanGlobal, T.PLAN_GLOBAL.name, qos_profile=RELIABLE)
        belief.t = 4.5
        msg = belief_to_msg(belief)
        pub.publish(msg)
        t0 = time.monotonic()
        while 4.5 not in gp._beliefs and time.monotonic() - t0 < 20:
            time.sleep(0.05)
        assert 4.5 in gp._beliefs, "the belief did not reach the global planner within 20 s"

        host = SimpleNamespace(client=cli, graph=SimpleNamespace(busy=lambda why: None),
                               get_logger=tester.node.get_logger)
        backend = ServiceGlobal(host, timeout=15.0)
        pose = np.array([3.0, 3.0, 0.4])
        t0 = time.monotonic()
        directive = backend.plan(pose, belief, 100.0, [])
        took = time.monotonic() - t0
        # Judged by the counters, not by how long the first plan took after its stall: the client
        # gave up on the first request at least once (one more resend per RESEND_AFTER the plan
        # takes beyond the stall), no call failed, the question was planned once, and every
        # resend was answered from the cache (the reply to the last one ended the wait, so the
        # server had taken all of them by then).
        print(f"first call: {took:.2f} s, {backend.resends} resends, {gp.repeated} answered from the cache")
        assert backend.resends >= 1 and backend.failures == 0
        assert gp.calls == 1 and gp.repeated == backend.resends   # planned once, every repeat from the cache
        assert took >= RESEND_AFTER
        once = serve_plan(GlobalPlanner(grid, params, seed=0), pose, belief_from_msg(msg, params, grid), 100.0, [])
        assert directive.v_next_id == once.v_next_id and directive.t_local == once.t_local
        assert np.array_equal(directive.route_ids, once.route_ids)

        # Another question is planned, and only the last answer is kept (a resend, should a plan
        # take longer than RESEND_AFTER on a loaded machine, is answered from the cache too).
        def counts():
            return gp.calls, gp.repeated - backend.resends

        base = counts()
        other = backend.plan(pose, belief, 90.0, [])
        assert counts() == (base[0] + 1, base[1]) and other.t_local <= 90.0 and backend.failures == 0
        backend.plan(pose, belief, 90.0, [])
        assert counts() == (base[0] + 1, base[1] + 1)          # the same question: from the cache
        backend.plan(pose, belief, 100.0, [])
        assert counts() == (base[0] + 2, base[1] + 1)          # the first question again: planned again
    finally:
        for s in reversed(spins):
            s.stop()
        gp.destroy_node()
        rclpy.try_shutdown(context=context)
