"""/diagnostics for every node (issue 25): a ``diagnostic_msgs/DiagnosticArray`` once a second.

The ROS convention that rqt_robot_monitor, the diagnostic aggregator and Foxglove read: one
``DiagnosticStatus`` per node, named ``<node>: health``, with the level (OK / WARN / ERROR), a
one-line message naming every figure that crossed its limit, and the node's figures as key
values.  The figures and their limits are the node's own (himos_core/health.py, ROS-free).
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from himos_core.health import Health
from himos_core.ros import topics as T
from himos_core.ros.common import qos, steady_clock

PERIOD = 1.0
HARDWARE_ID = "himos"


def to_status(health: Health, name: str) -> DiagnosticStatus:
    return DiagnosticStatus(level=bytes([health.level]), name=name, message=health.message,
                            hardware_id=HARDWARE_ID,
                            values=[KeyValue(key=k, value=v) for k, v in health.values.items()])


class NodeDiagnostics:
    """Publishes ``collect() -> Health`` of ``node`` on /diagnostics every ``period`` seconds of
    the steady clock (sim time may stand still)."""

    def __init__(self, node, collect, period: float = PERIOD) -> None:
        self.node, self.collect = node, collect
        self.name = f"{node.get_name()}: health"
        self.last: Health | None = None
        self._pub = node.create_publisher(DiagnosticArray, T.DIAGNOSTICS.rel, qos(T.DIAGNOSTICS))
        self._timer = node.create_timer(period, self.publish, clock=steady_clock())

    def publish(self) -> None:
        try:
            health = self.collect()
        except Exception as exc:  # noqa: BLE001 - a broken figure must not take the node down
            health = Health(self.node.get_name())
            health.raise_to(2, f"diagnostics failed: {exc!r}")
        self.last = health
        msg = DiagnosticArray(status=[to_status(health, self.name)])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(msg)
