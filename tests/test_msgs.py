"""The generated himos_msgs interfaces import, and PlanGlobal round-trips between two nodes."""
from __future__ import annotations

import pytest

from himos_core.ros import topics as T

pytestmark = pytest.mark.ros


def test_all_interfaces_import_with_documented_constants():
    from himos_msgs.msg import (
        BeliefState,
        DlcSample,
        GlobalDirective,
        GlobalSolveStats,
        LocalPlan,
        MissionStatus,
        ScoutingObservation,
    )
    from himos_msgs.srv import PlanGlobal

    assert ScoutingObservation.SENSOR_FLS != ScoutingObservation.SENSOR_FLC
    assert {MissionStatus.STATE_RUNNING, MissionStatus.STATE_FINISHED, MissionStatus.STATE_FAILED} == {0, 1, 2}
    assert LocalPlan.STATUS_SOLVED == 0
    obs = ScoutingObservation(cells=[1, 2], outcomes=[0, 1], distances=[0.5, 1.5])
    assert list(obs.cells) == [1, 2] and list(obs.outcomes) == [0, 1]
    directive = GlobalDirective(t_local=12.5, stats=GlobalSolveStats(n_nodes=3))
    assert directive.stats.n_nodes == 3
    assert isinstance(PlanGlobal.Response().directive, GlobalDirective)
    assert hasattr(BeliefState(), "substrate_logodds") and hasattr(DlcSample(), "newly_sampled")


def test_plan_global_round_trip_in_process_executor(ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from himos_msgs.srv import PlanGlobal

    server = Node("test_plan_global_server", context=ros_context)
    client_node = Node("test_plan_global_client", context=ros_context)
    seen = []

    def handle(request, response):
        seen.append((request.pose.position.x, request.t_remaining, list(request.visited_ids)))
        response.success = request.t_remaining >= 0.0
        response.message = "ok" if response.success else "negative t_remaining"
        response.directive.v_next.x = request.pose.position.x + 4.0
        response.directive.t_local = 6.0 * 4.0
        return response

    server.create_service(PlanGlobal, T.PLAN_GLOBAL.name, handle)
    client = client_node.create_client(PlanGlobal, T.PLAN_GLOBAL.name)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(server)
    executor.add_node(client_node)
    try:
        assert client.wait_for_service(timeout_sec=10.0)
        for t_rem, expect in [(100.0, True), (-1.0, False)]:
            request = PlanGlobal.Request(t_remaining=t_rem, visited_ids=[3, 7])
            request.pose.position.x = 10.0
            future = client.call_async(request)
            executor.spin_until_future_complete(future, timeout_sec=10.0)
            reply = future.result()
            assert reply is not None, "no reply within 10 s"
            assert reply.success is expect
            assert reply.directive.v_next.x == pytest.approx(14.0)
            assert reply.directive.t_local == pytest.approx(24.0)
        assert seen == [(10.0, 100.0, [3, 7]), (10.0, -1.0, [3, 7])]
    finally:
        executor.shutdown()
        server.destroy_node()
        client_node.destroy_node()


@pytest.mark.slow
def test_doctor_round_trip_across_processes():
    from himos_planning import doctor

    assert doctor.run(calls=5) == 0


@pytest.mark.slow
def test_doctor_retries_a_first_call_left_unanswered(monkeypatch, capsys):
    # The responder holds its first answer 3 s, past the 2 s a first try waits: as when Fast DDS
    # drops an answer sent before the responder matched the client.  The second try goes through.
    from himos_planning import doctor

    import re

    monkeypatch.setenv(doctor._STALL_ENV, "3")
    assert doctor.run(calls=2) == 0
    out = capsys.readouterr().out
    print(out)
    # The first try cannot be answered (held 3 s, waited 2 s); which later try gets through
    # depends on when the held answers arrive, so any of the retries may be the one.
    m = re.search(r"first round trip answered at try (\d+)", out)
    assert m and 2 <= int(m.group(1)) <= doctor._WARM_UP_TRIES, out
    assert "2 PlanGlobal round trips across processes OK" in out
