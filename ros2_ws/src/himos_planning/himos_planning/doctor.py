"""``himos doctor``: check that this installation can run the HIMoS node graph.

It imports the generated interfaces and times service round trips of the global-planner
interface (himos_msgs/srv/PlanGlobal) to a responder in a *separate process*, i.e. over DDS
exactly as the node graph talks.  The responder answers with the request's own numbers, so a
wrong field mapping or a lost request is detected, not only a missing reply.  The first call
after discovery gets up to three tries (see ``_WARM_UP_TRIES``); every timed call after it must
come back.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time

from himos_core.ros.env import apply_discovery_defaults

_SERVE_SECONDS = 30.0
#: The first call after discovery may go unanswered: Fast DDS drops a response sent before the
#: responder has matched this client's reply reader (it waits only max_blocking_time, 100 ms, for
#: that; ros2/rmw_fastrtps#704), and on a loaded machine matching can take longer.  So the first
#: round trip gets a few tries; every timed one after it must come back.
_WARM_UP_TRIES, _WARM_UP_TIMEOUT_S, _CALL_TIMEOUT_S = 3, 2.0, 5.0
#: test hook: the responder holds its first answer this long [s] (tests/test_msgs.py)
_STALL_ENV = "HIMOS_DOCTOR_STALL_FIRST_S"


def _serve(service: str) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    from himos_msgs.srv import PlanGlobal

    rclpy.init()
    node = Node("himos_doctor_responder")

    stall = [float(os.environ.get(_STALL_ENV, "0") or 0.0)]

    def echo(request, response):
        if stall[0] > 0:
            time.sleep(stall[0])
            stall[0] = 0.0
        response.success = True
        response.message = "echo"
        response.directive.t_local = request.t_remaining
        response.directive.v_next.x = request.pose.position.x
        response.directive.v_next.y = request.pose.position.y
        return response

    node.create_service(PlanGlobal, service, echo)
    print("ready", flush=True)
    deadline = time.monotonic() + _SERVE_SECONDS
    try:
        while rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # the checker is done with us: a normal end
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _round_trip(rclpy, node, client, srv, i: int, timeout: float) -> float | bool | None:
    """One PlanGlobal call numbered ``i``: its round-trip time [s]; False if the echo came back
    wrong; None if no answer came within ``timeout``."""
    request = srv.Request()
    request.t_remaining = float(i) + 0.5
    request.pose.position.x = 2.0 * i
    start = time.perf_counter()
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    reply = future.result() if future.done() else None
    if reply is None:
        client.remove_pending_request(future)
        return None
    if reply.directive.t_local != request.t_remaining or reply.directive.v_next.x != 2.0 * i:
        return False
    return time.perf_counter() - start


def run(calls: int = 20) -> int:
    """Run the check and print one line per step; return a process exit code."""
    apply_discovery_defaults()
    from himos_core import numerics

    st = numerics.state(load_all=True)
    print(f"doctor: {numerics.summary(st)}")
    v = st["versions"]
    print("doctor: " + ", ".join(f"{k} {v[k]}" for k in ("numpy", "scipy", "casadi", "numba", "llvmlite", "glibc") if v.get(k)))
    if st["problems"]:
        print("doctor: the numerics asked for are not in force; runs will not repeat elsewhere", file=sys.stderr)
        return 1
    t0 = time.monotonic()
    try:
        import rclpy
        from rclpy.node import Node

        from himos_msgs.msg import GlobalDirective, LocalPlan, MissionStatus, ScoutingObservation
        from himos_msgs.srv import PlanGlobal
    except ImportError as exc:
        print(f"doctor: cannot import the ROS 2 interfaces ({exc}); run `make setup`", file=sys.stderr)
        return 1
    del GlobalDirective, LocalPlan, MissionStatus, ScoutingObservation
    print(f"doctor: rclpy and himos_msgs import ({time.monotonic() - t0:.2f} s)")

    service = f"/himos/doctor_{os.getpid()}"
    responder = subprocess.Popen(
        [sys.executable, "-m", "himos_planning.doctor", "--serve", service],
        stdout=subprocess.PIPE, text=True,
    )
    rclpy.init()
    node = Node("himos_doctor")
    try:
        if responder.stdout.readline().strip() != "ready":
            print("doctor: the responder process failed to start", file=sys.stderr)
            return 1
        client = node.create_client(PlanGlobal, service)
        if not client.wait_for_service(timeout_sec=10.0):
            print(f"doctor: no DDS discovery of {service} within 10 s", file=sys.stderr)
            return 1
        print(f"doctor: discovered the responder process over DDS ({time.monotonic() - t0:.2f} s)")
        for attempt in range(1, _WARM_UP_TRIES + 1):
            first = _round_trip(rclpy, node, client, PlanGlobal, -1, _WARM_UP_TIMEOUT_S)
            if first is not None:
                break
        if first is None:
            print(f"doctor: no answer to {_WARM_UP_TRIES} first calls ({_WARM_UP_TIMEOUT_S:g} s each)", file=sys.stderr)
            return 1
        if first is False:
            print("doctor: the first call came back with wrong fields", file=sys.stderr)
            return 1
        if attempt > 1:
            print(f"doctor: first round trip answered at try {attempt} (an answer sent before the responder "
                  f"matched this client is lost)")
        round_trips = []
        for i in range(calls):
            took = _round_trip(rclpy, node, client, PlanGlobal, i, _CALL_TIMEOUT_S)
            if took is None:
                print(f"doctor: call {i} timed out after {_CALL_TIMEOUT_S:g} s", file=sys.stderr)
                return 1
            if took is False:
                print(f"doctor: call {i} came back with wrong fields", file=sys.stderr)
                return 1
            round_trips.append(took)
        ms = sorted(1e3 * r for r in round_trips)
        print(
            f"doctor: {calls} PlanGlobal round trips across processes OK: "
            f"median {statistics.median(ms):.2f} ms, max {ms[-1]:.2f} ms"
        )
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        responder.terminate()
        try:
            responder.wait(timeout=5)
        except subprocess.TimeoutExpired:
            responder.kill()


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--serve":
        apply_discovery_defaults()
        sys.exit(_serve(sys.argv[2]))
    sys.exit(run())
