"""``himos_sim_node``: the seabed world, the vehicle and its three sensors behind ROS 2 topics.

Publishes (map frame, stamps in mission time):
    /clock                         rosgraph_msgs/Clock (lockstep mode: the mission's sim time)
    /himos/odom                    nav_msgs/Odometry, the vehicle pose after each step
    /himos/observations/fls, /flc  himos_msgs/ScoutingObservation, every 0.5 s
    /himos/dlc                     himos_msgs/DlcSample (footprint, targets, sampling count)
    /himos/mission/status          himos_msgs/MissionStatus
    /himos/truth/substrate, /coral nav_msgs/OccupancyGrid once, transient local (for display)
Subscribes:
    /himos/cmd_vel                 geometry_msgs/Twist, body frame (linear.x surge, linear.y sway,
                                   angular.z yaw rate); clipped to the limits and counted

Time modes (parameter ``mode``):
    lockstep (default)  the simulator advances one 0.5 s step only when the command for the
                        current step has arrived: one Twist per published update.  Same map,
                        seed and parameters give the same mission as ``himos run``.
    realtime            a 2 Hz wall-clock timer steps the vehicle with the latest command; a step
                        without a new command since the previous one counts as a late plan.

Parameters: map (file or suite name), start [x, y, yaw], budget [s], seed, params_file ('' =
shipped file), mode.  Invalid parameters stop the node at start with one error line.
"""
from __future__ import annotations

import math
import sys

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from himos_msgs.msg import DlcSample, MissionStatus, ScoutingObservation
from himos_sim.nodes.common import LATCHED, LATEST, RELIABLE, ParameterError, finite_floats, resolve_map_path, run_node
from himos_sim.nodes.convert import FRAME, dlc_to_msg, observation_to_msg, occupancy_grid, to_pose, to_time
from himos_sim.params import load_params
from himos_sim.simulator import Simulator
from himos_sim.world.map_io import load_map

OBSERVATION_TOPICS = ("/himos/observations/fls", "/himos/observations/flc", "/himos/dlc")


class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__("himos_sim", **kwargs)
        self.declare_parameter("map", "easy_01")
        self.declare_parameter("start", [3.0, 3.0, 0.7853981633974483])
        self.declare_parameter("budget", 2000.0)
        self.declare_parameter("seed", 0)
        self.declare_parameter("params_file", "")
        self.declare_parameter("mode", "lockstep")
        # Listeners of /himos/mission/status to wait for before the first update (the launcher
        # and a recorder), so that nothing of the mission is published before they listen.
        self.declare_parameter("wait_for_status_listeners", 0)

        self.mode = self.get_parameter("mode").value
        if self.mode not in ("lockstep", "realtime"):
            raise ParameterError(f"parameter 'mode' must be 'lockstep' or 'realtime', got {self.mode!r}")
        self.budget = float(self.get_parameter("budget").value)
        if not (math.isfinite(self.budget) and self.budget > 0):
            raise ParameterError(f"parameter 'budget' must be a positive number of seconds, got {self.budget}")
        params_file = self.get_parameter("params_file").value or None
        self.params = load_params(params_file)
        self.world = load_map(resolve_map_path(self.get_parameter("map").value))
        start = np.array(finite_floats(self, "start", 3))
        seed = int(self.get_parameter("seed").value)
        self.sim = Simulator(self.world, start, self.params, seed)
        self.dt = self.params.vehicle.dt
        self.n_steps = int(math.floor(self.budget / self.dt + 1e-9))
        self.rejected = 0
        self.late = 0
        self._fresh_command = False
        self._latest = np.zeros(3)
        self.finished = False
        self.timeline: list[list[float]] = []    # [t_s, sampled], as in the batch runner's result
        self.trajectory: list[list[float]] = []  # [t_s, x, y, yaw]

        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.pub_odom = self.create_publisher(Odometry, "/himos/odom", LATEST)
        self.pub_fls = self.create_publisher(ScoutingObservation, "/himos/observations/fls", RELIABLE)
        self.pub_flc = self.create_publisher(ScoutingObservation, "/himos/observations/flc", RELIABLE)
        self.pub_dlc = self.create_publisher(DlcSample, "/himos/dlc", RELIABLE)
        self.pub_status = self.create_publisher(MissionStatus, "/himos/mission/status", RELIABLE)
        self.pub_truth_s = self.create_publisher(OccupancyGrid, "/himos/truth/substrate", LATCHED)
        self.pub_truth_c = self.create_publisher(OccupancyGrid, "/himos/truth/coral", LATCHED)
        self.create_subscription(Twist, "/himos/cmd_vel", self.on_cmd, RELIABLE)

        stamp = to_time(0.0)
        g = self.world.grid
        self.pub_truth_s.publish(occupancy_grid(g, np.where(self.world.substrate.ravel(), 100, 0), stamp))
        self.pub_truth_c.publish(occupancy_grid(g, np.where(self.world.targets.ravel(), 100, 0), stamp))
        self.get_logger().info(
            f"{self.world.name}: {self.world.total_targets} targets, budget {self.budget:.0f} s, mode {self.mode}")
        # The first update goes out once a belief mapper listens and a planner commands: a
        # volatile observation sent before that would be lost, and lockstep would wait forever.
        self._start_timer = self.create_timer(0.1, self._first_update)
        self._tick = None

    def _first_update(self) -> None:
        # All three: the mapper fuses a step only once it has its FLS, FLC and DLC parts, so a
        # first update sent before one of them is matched would never be fused (lockstep stall).
        if any(self.count_subscribers(t) < 1 for t in OBSERVATION_TOPICS) or self.count_publishers("/himos/cmd_vel") < 1:
            return
        if self.count_subscribers("/himos/mission/status") < int(self.get_parameter("wait_for_status_listeners").value):
            return
        self._start_timer.cancel()
        self.get_logger().info("mapper and planner present: mission starts")
        self.publish_update()
        if self.mode == "realtime":
            self._tick = self.create_timer(self.dt, self._realtime_step)

    # -- publishing --------------------------------------------------------------------------
    def publish_update(self) -> None:
        """Sense at the current pose and publish everything for this step."""
        update = self.sim.sense()
        p = update.dlc.pose
        self.timeline.append([self.sim.t, self.sim.sampled])
        self.trajectory.append([self.sim.t, float(p[0]), float(p[1]), float(p[2])])
        stamp = to_time(self.sim.t)
        self.pub_clock.publish(Clock(clock=stamp))
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = FRAME
        odom.child_frame_id = "base_link"
        odom.pose.pose = to_pose(self.sim.pose)
        self.pub_odom.publish(odom)
        self.pub_fls.publish(observation_to_msg(update.fls))
        self.pub_flc.publish(observation_to_msg(update.flc))
        self.pub_dlc.publish(dlc_to_msg(update.dlc))
        self.finished = self.sim.steps >= self.n_steps
        self.publish_status()

    def publish_status(self, message: str = "") -> None:
        st = MissionStatus()
        st.header.stamp = to_time(self.sim.t)
        st.header.frame_id = FRAME
        st.state = MissionStatus.STATE_FINISHED if self.finished else MissionStatus.STATE_RUNNING
        st.elapsed = self.sim.t
        st.budget = self.budget
        st.sampled = self.sim.sampled
        st.total_targets = self.world.total_targets
        st.confirmation_ratio = self.sim.sampled / max(self.world.total_targets, 1)
        extras = []
        if self.sim.vehicle.clipped:
            extras.append(f"{self.sim.vehicle.clipped} commands clipped")
        if self.rejected:
            extras.append(f"{self.rejected} commands rejected")
        if self.late:
            extras.append(f"{self.late} late plans")
        st.message = "; ".join([message] + extras if message else extras)
        self.pub_status.publish(st)

    # -- commands ----------------------------------------------------------------------------
    def _command(self, msg: Twist) -> np.ndarray | None:
        u = np.array([msg.linear.x, msg.linear.y, msg.angular.z])
        if not np.all(np.isfinite(u)):
            self.rejected += 1
            self.get_logger().warning(f"rejected command with non-finite values {u.tolist()}")
            return None
        return u

    def on_cmd(self, msg: Twist) -> None:
        u = self._command(msg)
        if u is None or self.finished:
            return
        if self.mode == "realtime":
            self._latest, self._fresh_command = u, True
            return
        self.sim.step(u)
        self.publish_update()

    def _realtime_step(self) -> None:
        if self.finished:
            self.publish_status()
            return
        if not self._fresh_command:
            self.late += 1
        self._fresh_command = False
        self.sim.step(self._latest)
        self.publish_update()


def main(args=None) -> int:
    return run_node(SimNode, "himos_sim_node", args)


if __name__ == "__main__":
    sys.exit(main())
