"""``himos_sim_node``: the seabed world, the vehicle and its three sensors behind ROS 2 topics.

Publishes (map frame, stamps in mission time):
    /clock                         rosgraph_msgs/Clock (lockstep mode: the mission's sim time)
    /himos/odom                    nav_msgs/Odometry, the vehicle pose after each step
    /himos/observations/fls, /flc  himos_msgs/ScoutingObservation, every 0.5 s
    /himos/dlc                     himos_msgs/DlcSample (footprint, targets, sampling count)
    /himos/mission/status          himos_msgs/MissionStatus
    /himos/truth/substrate, /coral nav_msgs/OccupancyGrid once, transient local (for display)
    /tf, /tf_static                odom -> base_link every update; map -> odom and the sensor mounts once,
                                   and earth -> map (ECEF, REP-105) for a map with an earth block
    /himos/graph/state             (read) the graph's start-up handshake, see himos_core/ros/lockstep.py
Subscribes:
    /himos/cmd_vel                 geometry_msgs/TwistStamped, body frame (linear.x surge, linear.y
                                   sway, angular.z yaw rate); header.stamp = mission time of the
                                   step it is for; clipped to the limits and counted

The mission starts (t = 0) once every node named in ``wait_for_nodes`` has announced itself
and every writer of every topic they need has matched all its readers (himos_core/ros/lockstep.py).

Time modes (parameter ``mode``):
    lockstep (default)  the simulator advances one 0.5 s step only when the command stamped with
                        the current step has arrived.  Same map, seed and parameters give the
                        same mission as ``himos run``.  Commands with another stamp (duplicates)
                        are ignored.  If no command comes within ``resend_after`` seconds and a
                        node is idle without having answered the update, the update is
                        published again, unchanged (receivers de-duplicate by stamp); after
                        ``stall_report`` seconds, and every ``stall_report`` seconds after, the
                        node that has not answered, and what it is doing, is logged and put into
                        the mission status.
    realtime            a 2 Hz wall-clock timer, started by the first command, steps the vehicle
                        with the command stamped for that step, which may arrive any time before;
                        a step without its command counts as a late plan (MissionStatus.late_plans)
                        and holds the previous command, as a vehicle controller holds its last
                        cmd_vel, but only while that command is younger than vehicle.cmd_timeout
                        (its stamp against the step's time, as ros2_control's diff_drive_controller
                        judges a stale command): after that the vehicle stops, and the step counts
                        in MissionStatus.stopped_steps.  A planner that dies therefore leaves the
                        vehicle moving at most cmd_timeout past the last step it commanded.  In
                        lockstep every step waits for its own command, so a command is never
                        stale and the timeout never applies (a lockstep run equals ``himos run``).

On a stop (SIGINT, SIGTERM, SIGHUP, the launcher's death) before the budget is spent, the node
publishes a last MissionStatus STOPPED that says why.  /diagnostics: late plans, stopped steps,
resent updates and stalls (himos_core/health.py).

Parameters: map (file or suite name), start [x, y, yaw], budget [s], seed, params_file ('' =
shipped file), mode, wait_for_nodes, resend_after [s], stall_report [s], and the parameter
file's world, vehicle (vehicle.cmd_timeout among them), sensors and frames values.  Invalid parameters
stop the node at start with one error line.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from himos_core.ros.params import declare_params
from himos_core.ros import topics as T
from himos_core.ros.common import (HimosNode, LATCHED, LATEST, RELIABLE, ParameterError, finite_floats, resolve_map_path,
                                   qos, run_node, steady_clock)
from himos_core.ros.convert import (BASE_FRAME, FRAME, ODOM_FRAME, base_transform, body_twist, dlc_to_msg, from_time,
                                    observation_to_msg, occupancy_grid, static_transforms, to_pose, to_time)
from himos_core.health import WARN, Health, Recent
from himos_core.ros.diagnostics import NodeDiagnostics
from himos_core.ros.lockstep import GRAPH_QOS, start_blockers, who_is_late
from himos_core.world.map_io import load_map
from himos_msgs.msg import DlcSample, MissionStatus, NodeState, ScoutingObservation
from himos_sim.simulator import Simulator

OBSERVATION_TOPICS = (T.OBS_FLS.name, T.OBS_FLC.name, T.DLC.name)
# The order an update flows through the graph: who has to answer before the next command.
UPDATE_CHAIN = ("belief_mapper", "local_planner")


class WorldNode(HimosNode):
    """What the simulators of one vehicle and of a fleet (fleet_sim_node.py) share: the map's
    earth -> map, and the start of t = 0 once the graph has announced and matched (lockstep.py).
    A subclass has ``world``, ``mode``, ``stall_report``, ``start_blockers()``, ``publish_update()``
    and ``_watchdog()``."""

    def _earth_pose(self):
        """(translation, quaternion) of the map frame in ECEF for a map with an earth block, else None."""
        earth = self.world.meta.get("earth")
        if earth is None:
            return None
        from himos_sim.world.georef import GeorefError, earth_transform

        try:
            tf = earth_transform(earth.epsg, earth.easting, earth.northing)
        except GeorefError as exc:
            raise ParameterError(f"map {self.world.meta.get('path', self.world.name)}: earth: {exc}") from None
        self.get_logger().info(f"earth -> map: EPSG:{earth.epsg} E {earth.easting:.2f} N {earth.northing:.2f} "
                               f"(lat {tf.lat:.7f}, lon {tf.lon:.7f}, grid convergence {tf.convergence_deg:.4f} deg)")
        return tf.translation, tf.quaternion

    def on_graph_state(self, msg: NodeState) -> None:
        self._graph[msg.node] = msg
        self._graph_at[msg.node] = time.monotonic()

    def _first_update(self) -> None:
        blockers = self.start_blockers()
        if blockers:
            waited = time.monotonic() - self._t_created
            if waited - self._reported_at >= self.stall_report:
                self._reported_at = waited
                self.get_logger().warning(f"not starting after {waited:.0f} s: {'; '.join(blockers)}")
            return
        self._start_timer.cancel()
        self.started = True
        self.get_logger().info("every node announced and matched: mission starts")
        self.publish_update()
        if self.mode == "lockstep":
            self._watch = self.create_timer(0.25, self._watchdog, clock=steady_clock())


class SimNode(WorldNode):
    def __init__(self, **kwargs):
        super().__init__("himos_sim", **kwargs)
        self.declare_parameter("map", "easy_01")
        self.declare_parameter("start", [3.0, 3.0, 0.7853981633974483])
        self.declare_parameter("budget", 2000.0)
        self.declare_parameter("seed", 0)
        self.declare_parameter("params_file", "")
        self.declare_parameter("mode", "lockstep")
        # Nodes whose start-up announcement the first update waits for (himos_core/ros/lockstep.py).
        self.declare_parameter("wait_for_nodes", list(UPDATE_CHAIN))
        self.declare_parameter("resend_after", 2.0)
        self.declare_parameter("stall_report", 5.0)

        self.mode = self.get_parameter("mode").value
        if self.mode not in ("lockstep", "realtime"):
            raise ParameterError(f"parameter 'mode' must be 'lockstep' or 'realtime', got {self.mode!r}")
        self.budget = float(self.get_parameter("budget").value)
        if not (math.isfinite(self.budget) and self.budget > 0):
            raise ParameterError(f"parameter 'budget' must be a positive number of seconds, got {self.budget}")
        self.wait_for = [n for n in self.get_parameter("wait_for_nodes").value if n]
        self.resend_after = float(self.get_parameter("resend_after").value)
        self.stall_report = float(self.get_parameter("stall_report").value)
        for name in ("resend_after", "stall_report"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ParameterError(f"parameter '{name}' must be a positive number of seconds, "
                                     f"got {getattr(self, name)}")
        self.params = declare_params(self, ("world", "vehicle", "sensors", "frames"))
        self.world = load_map(resolve_map_path(self.get_parameter("map").value))
        start = np.array(finite_floats(self, "start", 3))
        seed = int(self.get_parameter("seed").value)
        self.sim = Simulator(self.world, start, self.params, seed)
        self.dt = self.params.vehicle.dt
        self.n_steps = int(math.floor(self.budget / self.dt + 1e-9))
        self.rejected = 0
        self.late = 0
        self.stopped = 0                         # realtime: late steps stopped by the command timeout
        self.cmd_timeout = self.params.vehicle.cmd_timeout
        self._latest_k = 0                       # realtime: the step of the last command executed
        self._late_recent, self._stopped_recent = Recent(), Recent()
        self.resent = 0
        self.resends: list[tuple[float, str]] = []   # (mission time, why) of every resend
        self._commands: dict[int, np.ndarray] = {}   # realtime: step index -> command for it
        self._latest = np.zeros(3)
        self.finished = False
        self.started = False
        self.timeline: list[list[float]] = []    # [t_s, sampled], as in the batch runner's result
        self.trajectory: list[list[float]] = []  # [t_s, x, y, yaw]
        self._graph: dict[str, NodeState] = {}
        self._graph_at: dict[str, float] = {}     # wall time each node's state arrived
        self._last_update: list = []             # (publisher, message) of the last update, for a resend
        self._published_at = 0.0                 # wall time of the last update
        self._resent_at = 0.0
        self._reported_at = 0.0
        self._stall = ""

        self.pub_clock = self.create_publisher(Clock, T.CLOCK.rel, 10)
        self.pub_odom = self.create_publisher(Odometry, T.ODOM.rel, LATEST)
        self.pub_tf = self.create_publisher(TFMessage, T.TF.rel, qos(T.TF))
        self.pub_tf_static = self.create_publisher(TFMessage, T.TF_STATIC.rel, qos(T.TF_STATIC))
        self.pub_fls = self.create_publisher(ScoutingObservation, T.OBS_FLS.rel, RELIABLE)
        self.pub_flc = self.create_publisher(ScoutingObservation, T.OBS_FLC.rel, RELIABLE)
        self.pub_dlc = self.create_publisher(DlcSample, T.DLC.rel, RELIABLE)
        self.pub_status = self.create_publisher(MissionStatus, T.MISSION_STATUS.rel, RELIABLE)
        self.pub_truth_s = self.create_publisher(OccupancyGrid, T.TRUTH_SUBSTRATE.rel, LATCHED)
        self.pub_truth_c = self.create_publisher(OccupancyGrid, T.TRUTH_CORAL.rel, LATCHED)
        self._own_writers = {T.CLOCK.name: self.pub_clock, T.ODOM.name: self.pub_odom, T.TF.name: self.pub_tf,
                             T.TF_STATIC.name: self.pub_tf_static,
                             T.OBS_FLS.name: self.pub_fls, T.OBS_FLC.name: self.pub_flc,
                             T.DLC.name: self.pub_dlc, T.MISSION_STATUS.name: self.pub_status,
                             T.TRUTH_SUBSTRATE.name: self.pub_truth_s, T.TRUTH_CORAL.name: self.pub_truth_c}
        self.create_subscription(TwistStamped, T.CMD_VEL.rel, self.on_cmd, RELIABLE)
        self.create_subscription(NodeState, T.GRAPH_STATE.rel, self.on_graph_state, GRAPH_QOS)

        stamp = to_time(0.0)
        self.pub_tf_static.publish(TFMessage(transforms=static_transforms(self.params.frames, stamp,
                                                                          self._earth_pose())))
        self._prev_pose = self.sim.pose.copy()
        g = self.world.grid
        self.pub_truth_s.publish(occupancy_grid(g, np.where(self.world.substrate.ravel(), 100, 0), stamp))
        self.pub_truth_c.publish(occupancy_grid(g, np.where(self.world.targets.ravel(), 100, 0), stamp))
        self.get_logger().info(
            f"{self.world.name}: {self.world.total_targets} targets, budget {self.budget:.0f} s, mode {self.mode}; "
            f"waiting for {', '.join(self.wait_for) or 'nobody'}")
        self._t_created = time.monotonic()
        # Start-up and the lockstep watchdog run on the steady clock: with use_sim_time the node
        # clock only moves with /clock, which this node itself advances.
        self._start_timer = self.create_timer(0.1, self._first_update, clock=steady_clock())
        self._tick = None
        self._watch = None
        self.diagnostics = NodeDiagnostics(self, self.health)

    def start_blockers(self) -> list[str]:
        """What still keeps t = 0 from starting (himos_core/ros/lockstep.py); [] once all is matched."""
        own = {t: int(p.get_subscription_count()) for t, p in self._own_writers.items()}
        return start_blockers(self._graph, self.wait_for, [T.CMD_VEL.name], own, self.get_name())

    # -- publishing --------------------------------------------------------------------------
    def publish_update(self) -> None:
        """Sense at the current pose and publish everything for this step."""
        update = self.sim.sense()
        p = update.dlc.pose
        self.timeline.append([self.sim.t, self.sim.sampled])
        self.trajectory.append([self.sim.t, float(p[0]), float(p[1]), float(p[2])])
        stamp = to_time(self.sim.t)
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = ODOM_FRAME
        odom.child_frame_id = BASE_FRAME
        odom.pose.pose = to_pose(self.sim.pose)
        odom.twist.twist = body_twist(self._prev_pose, self.sim.pose, self.dt if self.sim.steps else 0.0)
        self._prev_pose = self.sim.pose.copy()
        self._last_update = [(self.pub_clock, Clock(clock=stamp)), (self.pub_odom, odom),
                             (self.pub_tf, TFMessage(transforms=[base_transform(self.sim.pose, stamp)])),
                             (self.pub_fls, observation_to_msg(update.fls)),
                             (self.pub_flc, observation_to_msg(update.flc)), (self.pub_dlc, dlc_to_msg(update.dlc))]
        for pub, msg in self._last_update:
            pub.publish(msg)
        self._published_at = self._resent_at = time.monotonic()
        self._reported_at = 0.0
        self._stall = ""
        self.finished = self.sim.steps >= self.n_steps
        self.publish_status()

    def publish_status(self, message: str = "", state: int | None = None) -> None:
        st = MissionStatus()
        st.header.stamp = to_time(self.sim.t)
        st.header.frame_id = FRAME
        st.state = state if state is not None else \
            MissionStatus.STATE_FINISHED if self.finished else MissionStatus.STATE_RUNNING
        st.elapsed = self.sim.t
        st.budget = self.budget
        st.sampled = self.sim.sampled
        st.total_targets = self.world.total_targets
        st.confirmation_ratio = self.sim.sampled / max(self.world.total_targets, 1)
        st.late_plans = self.late
        st.stopped_steps = self.stopped
        st.resent_updates = self.resent
        extras = []
        if self.sim.vehicle.clipped:
            extras.append(f"{self.sim.vehicle.clipped} commands clipped")
        if self.rejected:
            extras.append(f"{self.rejected} commands rejected")
        if self.late:
            extras.append(f"{self.late} late plans")
        if self.stopped:
            extras.append(f"{self.stopped} steps stopped by the command timeout")
        if self.resent:
            extras.append(f"{self.resent} updates resent")
        st.message = "; ".join([message] + extras if message else extras)
        self.pub_status.publish(st)

    # -- lockstep watchdog -------------------------------------------------------------------
    def _watchdog(self) -> None:
        """Resend an update nobody is working on; say who has not answered (module docstring)."""
        if self.finished:
            return
        now = time.monotonic()
        waited = now - self._published_at
        if waited < self.resend_after:
            return
        late = who_is_late(self._graph, self.sim.t, UPDATE_CHAIN)
        if late is None:   # everyone answered: the command was lost on its way here
            node, why, idle = UPDATE_CHAIN[-1], "local_planner answered, but its command did not arrive", True
        else:
            node, why = late[0], f"{late[0]} has not answered" + (f" ({late[1]})" if late[1] else "")
            idle = not late[1]   # a node that says what it is doing will answer; an idle one lost the update
        # Its state must also be old news: topics are not ordered among each other, so a fresh
        # 'answered' may overtake the command it follows.
        idle = idle and now - self._graph_at.get(node, 0.0) >= self.resend_after
        if idle and now - self._resent_at >= self.resend_after:
            self._resent_at = now
            self.resent += 1
            for pub, msg in self._last_update:   # unchanged: receivers de-duplicate by stamp
                pub.publish(msg)
            self.resends.append((self.sim.t, why))
            why += "; update resent"
            self.get_logger().info(f"resent the update at t = {self.sim.t:.1f} s after {waited:.1f} s: {why}")
        if waited >= self.stall_report and now - self._reported_at >= self.stall_report:
            self._reported_at = now
            self._stall = f"stalled {waited:.0f} s at t = {self.sim.t:.1f} s: {why}"
            self.get_logger().warning(self._stall)
            self.publish_status(self._stall)

    # -- commands ----------------------------------------------------------------------------
    def _command(self, msg: TwistStamped) -> tuple[int, np.ndarray] | None:
        u = np.array([msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z])
        t = from_time(msg.header.stamp)
        if not np.all(np.isfinite(u)) or not math.isfinite(t):
            self.rejected += 1
            self.get_logger().warning(f"rejected command with non-finite values {u.tolist()} at t = {t}")
            return None
        return int(round(t / self.dt)), u

    def on_cmd(self, msg: TwistStamped) -> None:
        got = self._command(msg)
        if got is None or self.finished or not self.started:
            return
        k, u = got
        if self.mode == "realtime":
            if k >= self.sim.steps:
                self._commands[k] = u
            if self._tick is None:
                # The clock starts with the first command, as a vehicle starts its mission once
                # its planner is up; from then on every step runs on time, with or without one.
                self._tick = self.create_timer(self.dt, self._realtime_step)
            return
        if k != self.sim.steps:
            return  # a duplicate of a command already executed (or not for this step)
        self.sim.step(u)
        self.publish_update()

    def _realtime_step(self) -> None:
        if self.finished:
            self.publish_status()
            return
        k = self.sim.steps
        u = self._commands.pop(k, None)
        for old in [j for j in self._commands if j < k]:
            del self._commands[old]
        if u is None:
            self.late += 1
            self._late_recent.add()
            if (k - self._latest_k) * self.dt >= self.cmd_timeout - 1e-9:
                # the last command is stale: the controller stops the vehicle (module docstring)
                if not self._stopped_recent.count():
                    self.get_logger().warning(
                        f"no command for t = {k * self.dt:.1f} s, the last one (t = {self._latest_k * self.dt:.1f} s) "
                        f"is older than cmd_timeout = {self.cmd_timeout:g} s: vehicle stopped")
                self.stopped += 1
                self._stopped_recent.add()
                u = np.zeros(3)
            else:
                u = self._latest
        else:
            self._latest_k = k
        self._latest = u
        self.sim.step(u)
        self.publish_update()

    # -- stop and health ---------------------------------------------------------------------
    def on_stop(self, reason: str) -> None:
        """The graph stops before the budget is spent: the last status says why (run_node)."""
        if self.started and not self.finished:
            self.publish_status(f"{self.get_name()}: {reason} at t = {self.sim.t:.1f} s", MissionStatus.STATE_STOPPED)
            self.pub_status.wait_for_all_acked(Duration(seconds=0.3))

    def health(self) -> Health:
        h = Health("himos_sim")
        h.value("mode", self.mode)
        h.value("state", "finished" if self.finished else "running" if self.started else "starting")
        h.value("t", float(self.sim.t))
        h.value("sampled", f"{self.sim.sampled} / {self.world.total_targets}")
        h.value("late_plans", self.late)
        h.value("stopped_steps", self.stopped)
        h.value("resent_updates", self.resent)
        h.value("clipped_commands", self.sim.vehicle.clipped)
        h.value("rejected_commands", self.rejected)
        h.check("late_recent", self._late_recent.count(), "late plans in 10 s")
        h.check("stopped_recent", self._stopped_recent.count(), "steps stopped by the command timeout in 10 s")
        if self._stall and not self.finished:
            h.raise_to(WARN, self._stall)
        if not self.started:
            blockers = self.start_blockers()
            h.value("waiting_for", "; ".join(blockers) or "nobody")
        return h


def main(args=None) -> int:
    return run_node(SimNode, "himos_sim_node", args)


if __name__ == "__main__":
    sys.exit(main())
