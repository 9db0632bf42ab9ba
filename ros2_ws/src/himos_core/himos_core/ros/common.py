"""What every HIMoS node shares: QoS profiles, parameter checks, map lookup and the main() loop."""
from __future__ import annotations

import math
import sys
import threading

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from himos_core.params import ParamError
from himos_core.ros.topics import QOS
from himos_core.world.catalogue import resolve_map_path  # noqa: F401  (re-exported for the nodes)
from himos_core.world.map_io import MapError


def profile(spec) -> QoSProfile:
    """The rclpy profile of a :class:`himos_core.ros.topics.QosSpec`."""
    return QoSProfile(depth=spec.depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE if spec.reliability == "reliable"
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.durability == "transient_local"
                      else DurabilityPolicy.VOLATILE)


def steady_clock():
    """A steady clock for timers that must run whatever the node's clock does (sim time stands
    still until the simulator publishes /clock)."""
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


# Data topics are reliable with a deep queue: in lockstep nothing may be dropped.
RELIABLE = profile(QOS["reliable"])
# Published once (ground truth for display).
LATCHED = profile(QOS["latched"])
# State topics (odometry, belief): a late joiner gets the latest messages, so startup order is free.
LATEST = profile(QOS["latest"])


class ParameterError(ValueError):
    """A node parameter is invalid (one line)."""


#: Descriptions of the nodes' own parameters (the parameter file's values: himos_core.ros.params).
NODE_PARAMETER_DOCS = {
    "map": "map file (YAML) or suite map name",
    "start": "start pose [x, y, yaw] in the map frame [m, m, rad]",
    "budget": "mission time budget T_total [s]",
    "seed": "seed of the sensor noise and of the planners",
    "mode": "lockstep (every step waits for the graph) or realtime (2 Hz wall clock)",
    "planner": "the planner the local planner node runs",
    "bag": "output folder of the bag (must not exist)",
    "topics": "topics to record (default: every recorded topic of the topic table)",
    "max_bag_duration": "seconds of mission per bag file (rosbag2 --max-bag-duration; 0 = one file)",
    "wait_for_nodes": "nodes whose start-up announcement the first update waits for",
    "resend_after": "lockstep: resend an update nobody answered after this many seconds [s]",
    "stall_report": "lockstep: say who holds the mission up every this many seconds [s]",
}


class HimosNode(Node):
    """A node whose parameters behave as ROS users expect: each has a description, an integer is
    accepted where a number is expected (``-p budget:=100``), and any other wrong type stops the
    node with one :class:`ParameterError` line instead of rclpy's traceback."""

    def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False):
        from rcl_interfaces.msg import ParameterDescriptor

        d = descriptor or ParameterDescriptor()
        if not d.description:
            d.description = NODE_PARAMETER_DOCS.get(name, "")
        d.dynamic_typing = True
        param = super().declare_parameter(name, value, d, ignore_override)
        got = param.value
        if value is None or got is None:
            return param
        if isinstance(value, float) and isinstance(got, int) and not isinstance(got, bool):
            param = Parameter(name, value=float(got))
            self.set_parameters([param])
        elif isinstance(value, (int, float)) and not isinstance(value, bool) and \
                (isinstance(got, bool) or not isinstance(got, (int, float))):
            raise ParameterError(f"parameter '{name}' must be a number, got {got!r}")
        elif isinstance(value, str) and not isinstance(got, str):
            raise ParameterError(f"parameter '{name}' must be a string, got {got!r}")
        elif isinstance(value, list) and not isinstance(got, list):
            raise ParameterError(f"parameter '{name}' must be a list, got {got!r}")
        return param


def finite_floats(node, name: str, count: int) -> list[float]:
    value = node.get_parameter(name).value
    try:
        values = [float(v) for v in value]
    except (TypeError, ValueError):
        raise ParameterError(f"parameter '{name}' must be {count} numbers, got {value!r}") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ParameterError(f"parameter '{name}' must be {count} finite numbers, got {value!r}")
    return values


class BackgroundSpin:
    """A helper node spun by a single-threaded executor of its own in a daemon thread.

    A callback that must wait for something another callback delivers (a service reply, a
    message) needs that delivery to run elsewhere.  rclpy's MultiThreadedExecutor would do it,
    but the rclpy of the Jazzy wheels (7.1) re-yields tasks queued for its workers and so
    busy-loops, holding the GIL that its own workers need (ros2/rclpy#1452): a lockstep mission
    spent a whole core there.  Two single-threaded executors block properly.
    """

    def __init__(self, node, owns_node: bool = True) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.node = node
        self._owns_node = owns_node
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(node)
        self._thread = threading.Thread(target=self._spin, name=f"spin:{node.get_name()}", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except ExternalShutdownException:
            pass

    def stop(self) -> None:
        self._executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=2.0)
        if self._owns_node:
            self.node.destroy_node()


def run_node(factory, name: str, args=None, executor_factory=None) -> int:
    """main() of a node: init, build (one error line on bad parameters), spin, clean shutdown."""
    from himos_core.ros.env import apply_discovery_defaults

    apply_discovery_defaults()
    rclpy.init(args=args)
    try:
        node = factory()
    except (ParameterError, ParamError, MapError, ValueError, ParameterException) as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        if executor_factory is not None:
            executor = executor_factory()
            executor.add_node(node)
            executor.spin()
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
