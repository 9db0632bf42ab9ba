"""Every HIMoS topic and service, once: name, message type, QoS and whether the bag records it.

**Names and namespaces.**  ``name`` is the topic's full name in the root namespace (``/himos/odom``),
what bags and offline tools see by default; nodes create their endpoints with the *relative*
:attr:`Topic.rel` (``himos/odom``), so a graph started in namespace ``/auv1`` uses ``/auv1/himos/odom``,
``/auv1/clock`` and ``/auv1/tf`` (:meth:`Topic.under`), and two vehicles share a ROS domain.

Publishers, subscribers, the recorder, replay, evaluation and the tests read this table, so a
topic is renamed in one place.  The module imports no ROS package (offline tools read bags with
it); :meth:`Topic.msg` returns the message class on demand, and the rclpy profile a topic is
published with is :func:`himos_core.ros.common.qos` (the ROS side of the table).

QoS classes (:data:`QOS`, plain data: the rclpy profiles of common.py and the offered QoS a bag
records are both built from it):

* ``reliable`` - data that must not be dropped in lockstep (commands, observations, plans), depth 50;
* ``latest`` - state a late joiner needs (odometry, belief layers, the directive): transient local, depth 10;
* ``latched`` - published once (the ground truth, for display): transient local, depth 1;
* ``clock`` - /clock, depth 10;
* ``graph`` - the lockstep start-up handshake (lockstep.py): transient local, depth 1;
* ``tf``, ``tf_static`` - what tf2_ros' broadcasters offer (depth 100; transient local, depth 1);
* ``diagnostics`` - /diagnostics, as diagnostic_updater publishes it (reliable, volatile), depth 10.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class QosSpec:
    """The QoS a publisher offers: keep-last history, reliable; ``durability`` volatile or
    transient_local (deadline, lifespan and lease are ROS's defaults, infinite)."""

    depth: int
    durability: str = "volatile"
    reliability: str = "reliable"
    history: str = "keep_last"


QOS: dict[str, QosSpec] = {
    "reliable": QosSpec(50),
    "latest": QosSpec(10, "transient_local"),
    "latched": QosSpec(1, "transient_local"),
    "clock": QosSpec(10),
    "graph": QosSpec(1, "transient_local"),
    "tf": QosSpec(100),                            # as tf2_ros' TransformBroadcaster
    "tf_static": QosSpec(1, "transient_local"),    # as tf2_ros' StaticTransformBroadcaster
    "diagnostics": QosSpec(10),
}


@dataclass(frozen=True)
class Topic:
    name: str
    type: str                 # ROS type name, "pkg/msg/Name"
    qos_class: str            # see the module docstring
    recorded: bool = True     # in the bag by default (``himos_recorder``)

    @property
    def rel(self) -> str:
        """The relative name nodes use: resolved against the node's namespace."""
        return self.name.lstrip("/")

    def under(self, namespace: str = "/") -> str:
        """The full name of this topic in ``namespace``."""
        return "/" + "/".join(p for p in (namespace.strip("/"), self.rel) if p)

    @property
    def offered_qos(self) -> QosSpec:
        return QOS[self.qos_class]

    @property
    def transient_local(self) -> bool:
        """Published transient-local: a subscription may ask for that durability."""
        return self.offered_qos.durability == "transient_local"

    def msg(self):
        """The message class (imports the message package)."""
        return import_type(self.type)


@dataclass(frozen=True)
class Service:
    name: str
    type: str                 # "pkg/srv/Name" (or "pkg/action/Name": an action, named like a service)

    @property
    def rel(self) -> str:
        return self.name.lstrip("/")

    def under(self, namespace: str = "/") -> str:
        """The full name of this service in ``namespace``."""
        return "/" + "/".join(p for p in (namespace.strip("/"), self.rel) if p)


def strip_namespace(full_name: str, namespace: str = "/") -> str:
    """The root-namespace name of a topic recorded in ``namespace`` (inverse of :meth:`Topic.under`)."""
    prefix = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return full_name[len(prefix):] if prefix and full_name.startswith(prefix + "/") else full_name


def import_type(ros_type: str):
    """``pkg/msg/Name`` or ``pkg/srv/Name`` -> the Python class."""
    pkg, kind, name = ros_type.split("/")
    return getattr(__import__(f"{pkg}.{kind}", fromlist=[name]), name)


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "clock")
ODOM = Topic("/himos/odom", "nav_msgs/msg/Odometry", "latest")
TF = Topic("/tf", "tf2_msgs/msg/TFMessage", "tf")
TF_STATIC = Topic("/tf_static", "tf2_msgs/msg/TFMessage", "tf_static")
CMD_VEL = Topic("/himos/cmd_vel", "geometry_msgs/msg/TwistStamped", "reliable")
OBS_FLS = Topic("/himos/observations/fls", "himos_msgs/msg/ScoutingObservation", "reliable")
OBS_FLC = Topic("/himos/observations/flc", "himos_msgs/msg/ScoutingObservation", "reliable")
DLC = Topic("/himos/dlc", "himos_msgs/msg/DlcSample", "reliable")
MISSION_STATUS = Topic("/himos/mission/status", "himos_msgs/msg/MissionStatus", "reliable")
TRUTH_SUBSTRATE = Topic("/himos/truth/substrate", "nav_msgs/msg/OccupancyGrid", "latched")
TRUTH_CORAL = Topic("/himos/truth/coral", "nav_msgs/msg/OccupancyGrid", "latched")
BELIEF_SUBSTRATE = Topic("/himos/belief/substrate", "nav_msgs/msg/OccupancyGrid", "latest")
BELIEF_CORAL = Topic("/himos/belief/coral", "nav_msgs/msg/OccupancyGrid", "latest")
BELIEF_ENTROPY = Topic("/himos/belief/entropy", "nav_msgs/msg/OccupancyGrid", "latest")
# The full-precision belief (360 kB per update) is a pure function of the recorded observations
# (``himos evaluate`` recomputes it), so the bag leaves it out unless asked.
BELIEF_STATE = Topic("/himos/belief/state", "himos_msgs/msg/BeliefState", "latest", recorded=False)
GLOBAL_DIRECTIVE = Topic("/himos/global/directive", "himos_msgs/msg/GlobalDirective", "latest")
LOCAL_PLAN = Topic("/himos/local/plan", "himos_msgs/msg/LocalPlan", "reliable")
LOCAL_PATH = Topic("/himos/local/path", "nav_msgs/msg/Path", "reliable")
MARKERS = Topic("/himos/markers", "visualization_msgs/msg/MarkerArray", "reliable")
GRAPH_STATE = Topic("/himos/graph/state", "himos_msgs/msg/NodeState", "graph", recorded=False)
# Every node's health at 1 Hz (himos_core/health.py), where rqt_robot_monitor and Foxglove look.
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "diagnostics")
# A fleet (issue 38): every vehicle's intent after each step, for the others' allocation and separation.
FLEET_INTENT = Topic("/himos/fleet/intent", "himos_msgs/msg/FleetIntent", "reliable")
# A fleet over an acoustic link (fleet mode channel): what each vehicle has heard of the others by each
# step, under the vehicle's namespace (/auv0/himos/fleet/heard), from himos_channel.
FLEET_HEARD = Topic("/himos/fleet/heard", "himos_msgs/msg/FleetHeard", "latest")

PLAN_GLOBAL = Service("/himos/plan_global", "himos_msgs/srv/PlanGlobal")
# The mission action of `himos mission --serve` (himos_sim/mission_control.py).
SURVEY = Service("/himos/survey", "himos_msgs/action/Survey")

TOPICS: tuple[Topic, ...] = (CLOCK, ODOM, TF, TF_STATIC, CMD_VEL, OBS_FLS, OBS_FLC, DLC, MISSION_STATUS, TRUTH_SUBSTRATE,
                             TRUTH_CORAL, BELIEF_SUBSTRATE, BELIEF_CORAL, BELIEF_ENTROPY, BELIEF_STATE,
                             GLOBAL_DIRECTIVE, LOCAL_PLAN, LOCAL_PATH, MARKERS, GRAPH_STATE, DIAGNOSTICS, FLEET_INTENT,
                             FLEET_HEARD)
BY_NAME: dict[str, Topic] = {t.name: t for t in TOPICS}
TRUTH_TOPICS = (TRUTH_SUBSTRATE, TRUTH_CORAL)
#: A fleet's topics at its root, one for the whole fleet (the simulator's clock, TF and team status,
#: the one belief and its grids, the handshake, the intents); every other topic is per vehicle,
#: under /auv0, /auv1, ...  The vehicles' nodes reach the root ones through remappings (mission_graph.py).
#: Over an acoustic link (fleet mode channel) there is no one belief: each vehicle's belief and its
#: grids are its own, under its namespace (the remapping is left out; lockstep.fleet_member resolves it).
FLEET_SHARED = frozenset(t.name for t in (CLOCK, TF, TF_STATIC, MISSION_STATUS, TRUTH_SUBSTRATE, TRUTH_CORAL,
                                          BELIEF_SUBSTRATE, BELIEF_CORAL, BELIEF_ENTROPY, BELIEF_STATE,
                                          GRAPH_STATE, DIAGNOSTICS, FLEET_INTENT))

