"""What every HIMoS node shares: QoS profiles, parameter checks, map lookup and the main() loop."""
from __future__ import annotations

import math
import os
import signal
import sys
import threading
import time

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


def qos(topic) -> QoSProfile:
    """The rclpy profile a publisher of ``topic`` (a :class:`himos_core.ros.topics.Topic`) offers."""
    return profile(topic.offered_qos)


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
    "vehicles": "a fleet (issue 38): the namespaces of its vehicles, in planning order ([''] = one vehicle)",
    "vehicle_index": "a fleet: this node's vehicle, an index into 'vehicles' (-1 = one vehicle)",
    "starts": "a fleet: the start poses, x, y, yaw of each vehicle in turn [m, m, rad]",
}


class HimosNode(Node):
    """A node whose parameters behave as ROS users expect: each has a description, an integer is
    accepted where a number is expected (``-p budget:=100``), and any other wrong type stops the
    node with one :class:`ParameterError` line instead of rclpy's traceback."""

    def __init__(self, node_name: str, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self._cli_args = kwargs.get("cli_args")

    def helper_node(self, name: str) -> Node:
        """A node of this node's own (an executor of its own for a call that waits: BackgroundSpin), in
        its namespace and with its remappings, so that in-process and as a process it reaches the
        same names as this node (a fleet's vehicle: /auv0/himos/plan_global, the root belief)."""
        return Node(name, context=self.context, namespace=self.get_namespace(), cli_args=self._cli_args)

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


#: Signals that stop a node or the launcher in order, like Ctrl-C (issue 25): what supervisors send.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: Set by the launcher (and the launch file) to its pid: a node whose parent dies stops by itself.
PARENT_ENV = "HIMOS_PARENT_PID"
PARENT_POLL = 0.25          # s between two looks at the parent (the PR_SET_PDEATHSIG back-up)
#: What the kernel sends when the launcher thread that started a node exits (PR_SET_PDEATHSIG).
#: Not SIGTERM: a SIGKILLed launcher's threads die one by one, and the first death can reach a node
#: while its parent pid still names the launcher, so that a SIGTERM here would be taken for a
#: supervisor's orderly stop (and the recorder would not linger for the others' last words).
PARENT_DEATH_SIGNAL = signal.SIGUSR2
PARENT_DEATH_WATCH = 2.0    # s of fast looks at the parent after PARENT_DEATH_SIGNAL
PARENT_DEATH_POLL = 0.005   # s between two of those looks
SPIN_PERIOD = 0.2           # s: the main loop's longest wait, i.e. how soon a stop request is seen


class StopRequest:
    """Why a process is stopping: the first of a stop signal, its parent's death, or a request."""

    def __init__(self) -> None:
        self.reason: str | None = None
        self.signal: int | None = None
        self.parent_died = False
        self.event = threading.Event()

    def request(self, reason: str, signum: int | None = None, parent_died: bool = False) -> None:
        if self.reason is None:
            self.reason, self.signal, self.parent_died = reason, signum, parent_died
        self.event.set()

    def __bool__(self) -> bool:
        return self.event.is_set()


def signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def install_stop_handlers(stop: StopRequest, parent: int | None = None) -> None:
    """SIGINT, SIGTERM and SIGHUP request an orderly stop (main thread only)."""

    def handler(signum, _frame):
        if parent is not None and os.getppid() != parent:
            stop.request(f"its launcher (pid {parent}) died", signum, parent_died=True)
        else:
            stop.request(f"stopped by {signal_name(signum)}", signum)

    for sig in STOP_SIGNALS:
        signal.signal(sig, handler)


def _set_pdeathsig(signum: int) -> bool:
    """Linux: the kernel sends ``signum`` when the thread that started this process exits."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(1, int(signum), 0, 0, 0) == 0      # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        return False


def watch_parent(stop: StopRequest, env=None) -> int | None:
    """If ``HIMOS_PARENT_PID`` names this process's parent, stop when that parent dies, however it
    dies (SIGKILL included).  On Linux PR_SET_PDEATHSIG delivers :data:`PARENT_DEATH_SIGNAL` when
    the launcher thread that started this process exits; the process then looks at its parent every
    5 ms for 2 s, so a launcher whose threads are still dying is caught at once, while a launcher
    thread that merely ended (the launcher alive) does not stop the node.  A thread that looks at
    the parent every 0.25 s is the back-up (other systems).  A process whose named parent is
    already gone stops at once.  Call from the main thread (it installs a signal handler).
    Returns the parent's pid."""
    env = os.environ if env is None else env
    try:
        parent = int(env.get(PARENT_ENV, ""))
    except ValueError:
        return None
    suspect = threading.Event()
    signal.signal(PARENT_DEATH_SIGNAL, lambda _signum, _frame: suspect.set())
    _set_pdeathsig(PARENT_DEATH_SIGNAL)
    if os.getppid() != parent:
        stop.request(f"its launcher (pid {parent}) died", parent_died=True)
        return parent

    def poll() -> None:
        while not stop:
            if suspect.wait(PARENT_POLL):
                suspect.clear()
                end = time.monotonic() + PARENT_DEATH_WATCH
                while os.getppid() == parent and time.monotonic() < end and not stop:
                    time.sleep(PARENT_DEATH_POLL)
            if os.getppid() != parent:
                stop.request(f"its launcher (pid {parent}) died", parent_died=True)
                return

    threading.Thread(target=poll, name="parent-watch", daemon=True).start()
    return parent


def run_node(factory, name: str, args=None, executor_factory=None) -> int:
    """main() of a node: init, build (one error line on bad parameters), spin until a stop, stop.

    A stop is SIGINT, SIGTERM or SIGHUP (:data:`STOP_SIGNALS`) or the death of the launcher
    (:func:`watch_parent`); each ends the spin within :data:`SPIN_PERIOD`, then the node's
    ``on_stop(reason)`` runs while the graph is still up (the local planner commands zero velocity
    there), then ``destroy_node`` (the recorder closes its bag).  When the launcher died, every node
    stops at once; a node with ``LINGER_AFTER_PARENT`` (the recorder) spins that many seconds more
    first, to take the others' last words.  Exit code 0 after a stop."""
    from himos_core.ros.env import apply_discovery_defaults
    from rclpy.signals import SignalHandlerOptions

    apply_discovery_defaults()
    stop = StopRequest()
    parent = watch_parent(stop)
    install_stop_handlers(stop, parent)
    # rclpy's own handlers would shut the context down before on_stop could still publish.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = factory()
    except (ParameterError, ParamError, MapError, ValueError, ParameterException) as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    from himos_core import numerics

    node.get_logger().info(numerics.summary(numerics.state()))
    executor = executor_factory() if executor_factory is not None else None
    if executor is None:
        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
        linger = float(getattr(node, "LINGER_AFTER_PARENT", 0.0)) if stop.parent_died else 0.0
        end = time.monotonic() + linger
        while time.monotonic() < end and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        stop.request("interrupted")
    finally:
        if stop.reason:
            node.get_logger().info(f"stopping: {stop.reason}")
        on_stop = getattr(node, "on_stop", None)
        if on_stop is not None and rclpy.ok():
            try:
                on_stop(stop.reason or "stopped")
            except Exception as exc:  # noqa: BLE001 - the node must still be destroyed
                print(f"{name}: on_stop failed: {exc!r}", file=sys.stderr)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
