"""``himos_recorder``: records every HIMoS topic into a rosbag2 MCAP bag (crash-safe, see recording.bag).

Parameters: ``bag`` (output folder, must not exist), ``topics`` (default: all of RECORDED; for a
fleet, ``vehicles`` = its namespaces, the shared ones at the root and each vehicle's under its namespace;
``own_beliefs``: a fleet over an acoustic link, whose beliefs and their grids are per vehicle),
``max_bag_duration`` (s of mission time per file, rosbag2's ``--max-bag-duration``; 0 = one file).

Start-up handshake: the recorder announces every topic it records on the graph-state topic
(himos_core/ros/lockstep.py); the simulator starts the mission only once every writer of those topics has
matched the recorder's reader, so the first commands and observations of a mission are never
missing from the bag.
Messages are taken serialised (raw CDR) from DDS and written untouched.  Log times are the
mission time on a wall-clock epoch (the recorder's start), so ``ros2 bag play`` and
``himos replay`` reproduce the mission's own timeline, at any rate.  The full-precision
/himos/belief/state (360 kB per update) is not recorded by default: it is a pure function of the
recorded observations, and ``himos evaluate`` recomputes it.

On a stop (SIGINT, SIGTERM, SIGHUP, the launcher's death; himos_core/ros/common.py ``run_node``)
the recorder closes its bag before it exits: every file complete, ``custom_data.complete: true``.
/diagnostics: the open file, bytes and messages written, free disk space at the bag, seconds since
the last message while the mission runs, write errors (himos_core/health.py).
"""
from __future__ import annotations

import json
import shutil
import sys
import time

import yaml

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from himos_core import numerics
from himos_core.health import ERROR, Health
from himos_core.param_keys import flatten
from himos_core.ros import topics as T
from himos_core.ros.common import HimosNode, ParameterError, run_node
from himos_core.ros.diagnostics import NodeDiagnostics
from himos_core.ros.lockstep import GraphMember
from himos_core.ros.params import ALL_SECTIONS, declare_params
from himos_planning.recording.bag import BagWriter

# Name -> type of what a bag holds by default, and of what it may hold on request (himos_core/ros/topics.py).
RECORDED = {t.name: t.type for t in T.TOPICS if t.recorded}
OPTIONAL = {T.BELIEF_STATE.name: T.BELIEF_STATE.type}
BELIEF_TOPICS = {t.name for t in (T.BELIEF_STATE, T.BELIEF_SUBSTRATE, T.BELIEF_CORAL, T.BELIEF_ENTROPY)}
# Topics published transient-local (state and display layers); the rest is volatile, and a
# subscription must not ask for more durability than the publisher offers.
_LATCHED_TOPICS = {t.name for t in T.TOPICS if t.transient_local}
# Logged at the latest mission time: no stamp, or (/diagnostics) a stamp on the node's clock, which
# in real time is the wall clock, not the mission's.
_UNSTAMPED_TYPES = {"rosgraph_msgs/msg/Clock", "visualization_msgs/msg/MarkerArray", "tf2_msgs/msg/TFMessage",
                    "diagnostic_msgs/msg/DiagnosticArray"}


_import = T.import_type


class RecorderNode(HimosNode):
    # When the launcher dies every node stops at once: record 0.5 s more, so that the bag has the
    # simulator's STOPPED status and the local planner's zero commands (run_node).
    LINGER_AFTER_PARENT = 0.5

    def __init__(self, **kwargs):
        super().__init__("himos_recorder", **kwargs)
        self.declare_parameter("bag", "")
        self.declare_parameter("topics", [""])
        # Written into the bag's metadata (custom_data) so offline tools can label the mission.
        self.declare_parameter("planner", "")
        self.declare_parameter("map", "")
        # A closed file is complete and listed in metadata.yaml: 120 s of mission per file bounds
        # what a killed recorder leaves to `himos bag recover` at a few MB.
        self.declare_parameter("max_bag_duration", 120.0)
        bag = self.get_parameter("bag").value
        max_bag_duration = self.get_parameter("max_bag_duration").value
        if not isinstance(max_bag_duration, (int, float)) or not max_bag_duration >= 0:
            raise ParameterError(f"parameter 'max_bag_duration' must be a non-negative number of seconds, "
                                 f"got {max_bag_duration!r}")
        if not bag:
            raise ParameterError("parameter 'bag' (output folder) is required")
        self.declare_parameter("vehicles", [""])
        self.declare_parameter("own_beliefs", False)
        # A fleet (issue 38): the shared topics once, at the root, and every vehicle's own under its
        # namespace (/auv0/himos/odom, ...); ``root`` names each by its topic-table entry.  Over an
        # acoustic link (``own_beliefs``: fleet mode channel) the belief and its grids are each vehicle's.
        fleet = [str(ns).strip("/") for ns in self.get_parameter("vehicles").value if str(ns).strip("/")]
        shared = T.FLEET_SHARED - (BELIEF_TOPICS if self.get_parameter("own_beliefs").value else set())
        self._root = {t: t for t in {**RECORDED, **OPTIONAL}}
        for ns in fleet:
            self._root.update({T.BY_NAME[t].under(ns): t for t in {**RECORDED, **OPTIONAL} if t not in shared})
        default = list(RECORDED) if not fleet else \
            [t for t in RECORDED if t in shared] + [n for n, t in self._root.items() if n != t and t in RECORDED]
        wanted = [t for t in self.get_parameter("topics").value if t] or default
        known = {name: {**RECORDED, **OPTIONAL}[root] for name, root in self._root.items()}
        unknown = [t for t in wanted if t not in known]
        if unknown:
            raise ParameterError(f"cannot record unknown topic {unknown[0]} (known: {', '.join(known)})")
        # The parameter file's values as the graph's nodes use them (the launcher gives every node
        # the same file and overrides), so the bag says what flew.
        self.declare_parameter("params_file", "")
        params = declare_params(self, ALL_SECTIONS)
        self.writer = BagWriter(bag, max_bag_duration=float(max_bag_duration),
                                custom_data={"planner": self.get_parameter("planner").value,
                                             "map": self.get_parameter("map").value,
                                             "namespace": self.get_namespace(),
                                             "params": yaml.safe_dump(flatten(params), sort_keys=False),
                                             # the graph's nodes inherit the launcher's environment,
                                             # so the recorder's numerics are theirs
                                             "numerics": json.dumps(numerics.state())})
        self.epoch_ns = time.time_ns()
        self.mission_ns = 0
        self._known = known
        self._subs = {}
        # ``topic`` (the table's root-namespace name) labels the handshake; the bag holds the name
        # the topic resolves to in this node's namespace (/auv1/himos/odom under /auv1).
        self._resolved = {t: self.resolve_topic_name(t.lstrip("/")) for t in wanted}
        for topic in wanted:
            self.writer.add_topic(self._resolved[topic], known[topic], T.BY_NAME[self._root[topic]].offered_qos)
            self._subscribe(topic)
        self.graph = GraphMember(self, wanted, {})
        self.messages = 0
        self.write_errors = 0
        self._last_error = ""
        self._last_message_at: float | None = None
        self._mission_state: int | None = None     # MissionStatus.state of the latest status
        self.diagnostics = NodeDiagnostics(self, self.health)
        self.get_logger().info(f"recording {len(wanted)} topics to {bag}")

    def _subscribe(self, topic: str) -> None:
        msgtype = self._known[topic]
        # Transient-local where the publisher is, to also catch what was latched before we joined.
        durability = DurabilityPolicy.TRANSIENT_LOCAL if self._root[topic] in _LATCHED_TOPICS else DurabilityPolicy.VOLATILE
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=durability)
        self._subs[topic] = self.create_subscription(_import(msgtype), topic.lstrip("/"),
                                                     self._callback(topic, msgtype), qos, raw=True)

    def _callback(self, topic: str, msgtype: str):
        stamped = msgtype not in _UNSTAMPED_TYPES

        has_time = stamped or msgtype == "rosgraph_msgs/msg/Clock"

        def write(data: bytes) -> None:
            stamp_ns = self.mission_ns
            if has_time:
                # header.stamp (or Clock.clock) is the first field after the 4-byte CDR
                # encapsulation header (little-endian on every platform ROS 2 targets here).
                sec = int.from_bytes(data[4:8], "little", signed=True)
                nsec = int.from_bytes(data[8:12], "little")
                stamp_ns = sec * 1_000_000_000 + nsec
                self.mission_ns = max(self.mission_ns, stamp_ns)
            try:
                self.writer.write(self._resolved[topic], self.epoch_ns + stamp_ns, data)
            except (OSError, ValueError) as exc:        # e.g. a full disk: say so, keep the node up
                self.write_errors += 1
                if self.write_errors == 1 or self.write_errors % 100 == 0:
                    self.get_logger().error(f"cannot write {topic} ({self.write_errors} errors): {exc}")
                self._last_error = str(exc)
                return
            self.messages += 1
            self._last_message_at = time.monotonic()
            if topic == T.MISSION_STATUS.name:
                # MissionStatus: header (stamp 8 bytes, frame_id string), then the uint8 state
                n = int.from_bytes(data[12:16], "little")
                if 16 + n < len(data):
                    self._mission_state = data[16 + n]
                if not self.graph.running:
                    self.graph.answered(stamp_ns * 1e-9)   # the mission runs: no more announcements

        return write

    def health(self) -> Health:
        h = Health("himos_recorder")
        w = self.writer
        h.value("bag", str(w.path))
        h.value("open_file", w.file.path if w.file is not None else "(closed)")
        try:
            size = sum(p.stat().st_size for p in w.path.glob("*.mcap"))
            free = shutil.disk_usage(w.path).free / 2**20
        except OSError:
            size, free = None, None
        h.value("bytes", size if size is not None else "n/a")
        h.value("messages", self.messages)
        h.value("files_closed", len(w.closed_files))
        h.check("free_disk_mib", free, "free disk at the bag [MiB]")
        running = self._mission_state == 0                      # MissionStatus.STATE_RUNNING
        idle = None if self._last_message_at is None else time.monotonic() - self._last_message_at
        h.check("idle_s", idle, "seconds since the last message", graded=running)
        h.value("write_errors", self.write_errors)
        if self.write_errors:
            h.raise_to(ERROR, f"{self.write_errors} messages could not be written: {self._last_error}")
        return h

    def destroy_node(self):
        self.writer.close()
        return super().destroy_node()


def main(args=None) -> int:
    return run_node(RecorderNode, "himos_recorder", args)


if __name__ == "__main__":
    sys.exit(main())
