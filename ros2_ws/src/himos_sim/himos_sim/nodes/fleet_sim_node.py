"""``himos_fleet_sim_node``: one seabed world with N vehicles on it, each behind its own topics (issue 38).

The simulator of a fleet's node graph, the node-graph twin of :func:`himos_sim.runner.fleet.run_fleet`
in its ``shared`` mode, and with himos_channel (channel_node.py) in its ``channel`` mode: the
vehicles' sensing and stepping are the same in both.  Vehicle k (namespace ``vehicles[k]``, e.g. ``auv0``) has its own entity
and topics:

    /auv0/himos/odom                       nav_msgs/Odometry (frames auv0/odom -> auv0/base_link)
    /auv0/himos/observations/fls, /flc     himos_msgs/ScoutingObservation
    /auv0/himos/dlc                        himos_msgs/DlcSample
    /auv0/himos/cmd_vel                    (read) geometry_msgs/TwistStamped, as for one vehicle

and the fleet shares, at the root: /clock (one mission time), /tf and /tf_static (map ->
auv0/odom -> auv0/base_link -> auv0/fls, ... : REP-105 per vehicle, frame prefixes), the truth
grids and /himos/mission/status, whose ``sampled`` is the team's (a target sampled by one vehicle
counts once: one DLC history for the fleet, as in batch).

Time modes (parameter ``mode``), as the one vehicle's simulator (sim_node.py):

* ``lockstep``: the fleet steps once the command stamped with the current step has come from
  every vehicle (an update no command answers within ``resend_after`` is published again,
  unchanged); the vehicles are stepped in the fleet's order, then all sense, in that order, from
  one generator seeded with the mission seed - draw for draw the batch runner's loop, so a fleet
  mission through the node graph equals ``himos run --vehicles N`` (a test checks).
* ``realtime``: a 2 Hz wall-clock timer, started once every vehicle has sent its first command,
  steps every vehicle with the command stamped for that step; a vehicle whose command is not there
  has a late plan (counted per vehicle) and holds its previous command while it is younger than
  vehicle.cmd_timeout, then stops.  MissionStatus.late_plans is the fleet's sum; its message
  names each vehicle's.

The least distance between two vehicles over the mission is kept (``min_separation_m``).

A vehicle lost (parameter ``lose``, ``K@T`` items, as ``himos run --lose``) senses at the step it
is lost, then neither senses, moves nor is waited for; the launcher kills its nodes then.

Parameters: map, vehicles (namespaces), starts (x, y, yaw per vehicle, flat), lose, budget, seed,
params_file, mode (lockstep | realtime), wait_for_nodes, stall_report, and the parameter file's world,
vehicle, sensors and frames values.  Invalid parameters stop the node with one error line.
"""
from __future__ import annotations

import math
import sys
import time
from itertools import combinations

import numpy as np
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from himos_core.health import WARN, Health
from himos_core.ros import topics as T
from himos_core.ros.common import LATCHED, LATEST, RELIABLE, ParameterError, qos, resolve_map_path, run_node, steady_clock
from himos_core.ros.convert import (BASE_FRAME, FRAME, ODOM_FRAME, base_transform, body_twist, dlc_to_msg, from_time,
                                    observation_to_msg, occupancy_grid, static_transforms, to_pose, to_time,
                                    vehicle_frame)
from himos_core.ros.diagnostics import NodeDiagnostics
from himos_core.ros.lockstep import GRAPH_QOS, start_blockers, who_is_late
from himos_core.ros.params import declare_params
from himos_core.world.map_io import load_map
from himos_msgs.msg import DlcSample, MissionStatus, NodeState, ScoutingObservation
from himos_planning.fleet import parse_lost
from himos_sim.runner.fleet import check_starts
from himos_sim.nodes.sim_node import WorldNode
from himos_sim.simulator import Simulator


class FleetSimNode(WorldNode):
    def __init__(self, **kwargs):
        super().__init__("himos_sim", **kwargs)
        self.declare_parameter("map", "easy_01")
        self.declare_parameter("vehicles", ["auv0", "auv1"])
        self.declare_parameter("starts", [3.0, 3.0, 0.7853981633974483, 47.0, 3.0, 2.356194490192345])
        self.declare_parameter("budget", 2000.0)
        self.declare_parameter("seed", 0)
        self.declare_parameter("params_file", "")
        self.declare_parameter("mode", "lockstep")
        self.declare_parameter("wait_for_nodes", [""])
        self.declare_parameter("stall_report", 5.0)
        self.declare_parameter("resend_after", 2.0)
        self.declare_parameter("lose", [""])
        self.mode = self.get_parameter("mode").value
        if self.mode not in ("lockstep", "realtime"):
            raise ParameterError(f"parameter 'mode' must be 'lockstep' or 'realtime', got {self.mode!r}")
        self.fleet = [str(ns).strip("/") for ns in self.get_parameter("vehicles").value if str(ns).strip("/")]
        if not self.fleet or len(set(self.fleet)) != len(self.fleet):
            raise ParameterError(f"parameter 'vehicles' must name each vehicle's namespace once, got {self.fleet!r}")
        starts = [float(v) for v in self.get_parameter("starts").value]
        if len(starts) != 3 * len(self.fleet) or not all(math.isfinite(v) for v in starts):
            raise ParameterError(f"parameter 'starts' must be 3 finite numbers per vehicle ({3 * len(self.fleet)}), "
                                 f"got {starts!r}")
        try:
            self.lost = parse_lost(self.get_parameter("lose").value, len(self.fleet))
        except ValueError as exc:
            raise ParameterError(f"parameter 'lose': {exc}") from None
        if len(self.lost) == len(self.fleet):
            raise ParameterError("parameter 'lose' loses every vehicle: at least one must fly")
        self.budget = float(self.get_parameter("budget").value)
        if not (math.isfinite(self.budget) and self.budget > 0):
            raise ParameterError(f"parameter 'budget' must be a positive number of seconds, got {self.budget}")
        self.stall_report = float(self.get_parameter("stall_report").value)
        self.resend_after = float(self.get_parameter("resend_after").value)
        for name in ("resend_after", "stall_report"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ParameterError(f"parameter '{name}' must be a positive number of seconds, "
                                     f"got {getattr(self, name)}")
        self.wait_for = [n for n in self.get_parameter("wait_for_nodes").value if n]
        self.params = declare_params(self, ("world", "vehicle", "sensors", "frames", "fleet"))
        self.world = load_map(resolve_map_path(self.get_parameter("map").value))
        poses = [starts[3 * k: 3 * k + 3] for k in range(len(self.fleet))]
        try:
            check_starts(poses, self.world, self.params.fleet.d_sep)
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
        seed = int(self.get_parameter("seed").value)
        rng = np.random.default_rng(seed)
        xi = np.zeros(self.world.grid.size, dtype=bool)        # the fleet's one DLC history
        self.sims = [Simulator(self.world, np.array(p), self.params, seed, rng=rng, sampled_mask=xi) for p in poses]
        self.dt = self.params.vehicle.dt
        self.n_steps = int(math.floor(self.budget / self.dt + 1e-9))
        self.steps = 0
        self.t = 0.0
        self.rejected = 0
        self.finished = self.started = False
        self.timeline: list[list[float]] = []                  # [t_s, team sampled]
        self.trajectories: list[list[list[float]]] = [[] for _ in self.sims]
        self.min_separation = math.inf
        self._commands: dict[int, np.ndarray] = {}             # vehicle -> its command for this step
        self._graph: dict[str, NodeState] = {}
        self._graph_at: dict[str, float] = {}
        self._published_at = self._resent_at = time.monotonic()
        self._reported_at = 0.0
        self._stall = ""
        self._last_update: list = []          # (publisher, message) of the last update, for a resend
        self.resent = 0
        # real time (module docstring): per vehicle, the commands by step, the last one flown and
        # the step it was for, and the late and stopped steps
        n = len(self.sims)
        self._ahead: list[dict[int, np.ndarray]] = [{} for _ in range(n)]
        self._latest = [np.zeros(3) for _ in range(n)]
        self._latest_k = [0] * n
        self._heard = [False] * n
        self.late = [0] * n
        self.stopped = [0] * n
        self.cmd_timeout = self.params.vehicle.cmd_timeout
        self._tick = None

        self.pub_clock = self.create_publisher(Clock, T.CLOCK.rel, 10)
        self.pub_tf = self.create_publisher(TFMessage, T.TF.rel, qos(T.TF))
        self.pub_tf_static = self.create_publisher(TFMessage, T.TF_STATIC.rel, qos(T.TF_STATIC))
        self.pub_status = self.create_publisher(MissionStatus, T.MISSION_STATUS.rel, RELIABLE)
        self.pub_truth_s = self.create_publisher(OccupancyGrid, T.TRUTH_SUBSTRATE.rel, LATCHED)
        self.pub_truth_c = self.create_publisher(OccupancyGrid, T.TRUTH_CORAL.rel, LATCHED)
        self._own_writers = {T.CLOCK.name: self.pub_clock, T.TF.name: self.pub_tf,
                             T.TF_STATIC.name: self.pub_tf_static, T.MISSION_STATUS.name: self.pub_status,
                             T.TRUTH_SUBSTRATE.name: self.pub_truth_s, T.TRUTH_CORAL.name: self.pub_truth_c}
        self.pubs = []
        for k, ns in enumerate(self.fleet):
            pubs = {"odom": self.create_publisher(Odometry, T.ODOM.under(ns), LATEST),
                    "fls": self.create_publisher(ScoutingObservation, T.OBS_FLS.under(ns), RELIABLE),
                    "flc": self.create_publisher(ScoutingObservation, T.OBS_FLC.under(ns), RELIABLE),
                    "dlc": self.create_publisher(DlcSample, T.DLC.under(ns), RELIABLE)}
            self.pubs.append(pubs)
            for topic, key in ((T.ODOM, "odom"), (T.OBS_FLS, "fls"), (T.OBS_FLC, "flc"), (T.DLC, "dlc")):
                self._own_writers[topic.under(ns)] = pubs[key]
            self.create_subscription(TwistStamped, T.CMD_VEL.under(ns), lambda m, k=k: self.on_cmd(k, m), RELIABLE)
        self.create_subscription(NodeState, T.GRAPH_STATE.rel, self.on_graph_state, GRAPH_QOS)

        stamp = to_time(0.0)
        earth = self._earth_pose()
        transforms = []
        for k, ns in enumerate(self.fleet):
            transforms += static_transforms(self.params.frames, stamp, earth, prefix=ns, with_map=k == 0)
        self.pub_tf_static.publish(TFMessage(transforms=transforms))
        self._prev_poses = [s.pose.copy() for s in self.sims]
        g = self.world.grid
        self.pub_truth_s.publish(occupancy_grid(g, np.where(self.world.substrate.ravel(), 100, 0), stamp))
        self.pub_truth_c.publish(occupancy_grid(g, np.where(self.world.targets.ravel(), 100, 0), stamp))
        self.get_logger().info(
            f"{self.world.name}: {self.world.total_targets} targets, {len(self.fleet)} vehicles "
            f"({', '.join('/' + ns for ns in self.fleet)}), budget {self.budget:.0f} s, {self.mode}; "
            f"waiting for {', '.join(self.wait_for) or 'nobody'}")
        self._t_created = time.monotonic()
        self._start_timer = self.create_timer(0.1, self._first_update, clock=steady_clock())
        self._watch = None
        self.diagnostics = NodeDiagnostics(self, self.health)

    def flying(self, k: int, t: float) -> bool:
        """Vehicle k flies step ``t`` (not lost by then: the mission's ``lose`` scenario)."""
        return t < self.lost.get(k, math.inf) - 1e-9

    def sensing(self, t: float) -> list[int]:
        """The vehicles that sense at ``t``: all at the start, then those that flew the step before."""
        return [k for k in range(len(self.sims)) if self.steps == 0 or self.flying(k, t - self.dt)]

    @property
    def sampled(self) -> int:
        return sum(s.sampled for s in self.sims)

    # -- start-up ----------------------------------------------------------------------------
    def start_blockers(self) -> list[str]:
        own = {t: int(p.get_subscription_count()) for t, p in self._own_writers.items()}
        return start_blockers(self._graph, self.wait_for, [T.CMD_VEL.under(ns) for ns in self.fleet], own,
                              self.get_name())

    # -- the fleet's step --------------------------------------------------------------------
    def publish_update(self) -> None:
        """Every vehicle senses, in the fleet's order, and its update goes out on its topics."""
        stamp = to_time(self.t)
        out = [(self.pub_clock, Clock(clock=stamp))]
        tfs = []
        up = self.sensing(self.t)
        for k, (ns, sim, pubs) in enumerate(zip(self.fleet, self.sims, self.pubs)):
            if k not in up:
                continue
            update = sim.sense()
            p = update.dlc.pose
            self.trajectories[k].append([sim.t, float(p[0]), float(p[1]), float(p[2])])
            odom = Odometry()
            odom.header.stamp = stamp
            odom.header.frame_id = vehicle_frame(ODOM_FRAME, ns)
            odom.child_frame_id = vehicle_frame(BASE_FRAME, ns)
            odom.pose.pose = to_pose(sim.pose)
            odom.twist.twist = body_twist(self._prev_poses[k], sim.pose, self.dt if sim.steps else 0.0)
            self._prev_poses[k] = sim.pose.copy()
            tfs.append(base_transform(sim.pose, stamp, prefix=ns))
            out += [(pubs["odom"], odom), (pubs["fls"], observation_to_msg(update.fls)),
                    (pubs["flc"], observation_to_msg(update.flc)), (pubs["dlc"], dlc_to_msg(update.dlc))]
        out.append((self.pub_tf, TFMessage(transforms=tfs)))
        for pub, msg in out:
            pub.publish(msg)
        self._last_update = out
        self.timeline.append([self.t, self.sampled])
        for a, b in combinations([self.sims[k] for k in up], 2):
            self.min_separation = min(self.min_separation, float(np.hypot(*(a.vehicle.x[:2] - b.vehicle.x[:2]))))
        self._published_at = self._resent_at = time.monotonic()
        self._reported_at = 0.0
        self._stall = ""
        self.finished = self.steps >= self.n_steps
        self.publish_status()

    def on_cmd(self, k: int, msg: TwistStamped) -> None:
        u = np.array([msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z])
        t = from_time(msg.header.stamp)
        if not np.all(np.isfinite(u)) or not math.isfinite(t):
            self.rejected += 1
            self.get_logger().warning(f"rejected command of /{self.fleet[k]} with non-finite values {u.tolist()}")
            return
        if self.mode == "realtime":
            self._realtime_command(k, int(round(t / self.dt)), u)
            return
        if self.finished or not self.started or int(round(t / self.dt)) != self.steps:
            return      # before the start, after the end, or a duplicate of a step already flown
        if not self.flying(k, self.t):
            return      # lost: its nodes may still speak, the vehicle no longer moves
        self._commands[k] = u
        if any(self.flying(j, self.t) and j not in self._commands for j in range(len(self.sims))):
            return
        for j, sim in enumerate(self.sims):      # in the fleet's order, as the batch loop steps them
            if j in self._commands:
                sim.step(self._commands[j])
            else:
                sim.t, sim.steps = sim.t + self.dt, sim.steps + 1     # lost: the clock goes on without it
        self._commands.clear()
        self.steps += 1
        self.t = self.sims[0].t
        self.publish_update()

    # -- real time -----------------------------------------------------------------------------
    def _realtime_command(self, k: int, step: int, u: np.ndarray) -> None:
        if self.finished or not self.started or step < self.steps:
            return
        self._ahead[k][step] = u
        self._heard[k] = True
        if self._tick is None and all(self._heard[j] or not self.flying(j, self.t) for j in range(len(self.sims))):
            # the fleet's clock starts once every planner is up, as one vehicle's with its first command
            self._tick = self.create_timer(self.dt, self._realtime_step)

    def _realtime_step(self) -> None:
        if self.finished:
            self.publish_status()
            return
        k_now = self.steps
        for j, sim in enumerate(self.sims):      # in the fleet's order, as in lockstep
            ahead = self._ahead[j]
            u = ahead.pop(k_now, None)
            for old in [i for i in ahead if i < k_now]:
                del ahead[old]
            if not self.flying(j, self.t):
                sim.t, sim.steps = sim.t + self.dt, sim.steps + 1
                continue
            if u is None:
                self.late[j] += 1
                if (k_now - self._latest_k[j]) * self.dt >= self.cmd_timeout - 1e-9:
                    if not self.stopped[j] or self.stopped[j] % 20 == 0:
                        self.get_logger().warning(
                            f"/{self.fleet[j]}: no command for t = {k_now * self.dt:.1f} s, the last one is older "
                            f"than cmd_timeout = {self.cmd_timeout:g} s: vehicle stopped")
                    self.stopped[j] += 1
                    u = np.zeros(3)
                else:
                    u = self._latest[j]
            else:
                self._latest_k[j] = k_now
            self._latest[j] = u
            sim.step(u)
        self.steps += 1
        self.t = self.sims[0].t
        self.publish_update()

    def _watchdog(self) -> None:
        """Resend the update when a command has not come within ``resend_after`` (unchanged: the
        receivers de-duplicate by stamp, and a planner that has answered answers again, intent and
        command); say who holds the fleet up every ``stall_report``."""
        if self.finished:
            return
        waited = time.monotonic() - self._published_at
        if waited >= self.resend_after and time.monotonic() - self._resent_at >= self.resend_after:
            self._resent_at = time.monotonic()
            self.resent += 1
            for pub, msg in self._last_update:
                pub.publish(msg)
            self.get_logger().info(f"resent the update at t = {self.t:.1f} s after {waited:.1f} s")
        if waited >= self.stall_report and time.monotonic() - self._reported_at >= self.stall_report:
            self._reported_at = time.monotonic()
            missing = [ns for k, ns in enumerate(self.fleet) if k not in self._commands and self.flying(k, self.t)]
            # who holds each one up, and what it said it was doing (its NodeState detail)
            fuser = "himos_channel" if "himos_channel" in self.wait_for else "belief_mapper"   # channel mode's
            late = [who_is_late(self._graph, self.t, (fuser, f"{ns}/local_planner")) for ns in missing]
            why = [f"/{ns}" + ("" if w is None else f" ({w[0]} has not answered" + (f": {w[1]})" if w[1] else ")"))
                   for ns, w in zip(missing, late)]
            self._stall = f"stalled {waited:.0f} s at t = {self.t:.1f} s: no command yet from {', '.join(why)}"
            self.get_logger().warning(self._stall)
            self.publish_status(self._stall)

    def publish_status(self, message: str = "", state: int | None = None) -> None:
        st = MissionStatus()
        st.header.stamp = to_time(self.t)
        st.header.frame_id = FRAME
        st.state = state if state is not None else \
            MissionStatus.STATE_FINISHED if self.finished else MissionStatus.STATE_RUNNING
        st.elapsed = self.t
        st.budget = self.budget
        st.sampled = self.sampled
        st.total_targets = self.world.total_targets
        st.confirmation_ratio = self.sampled / max(self.world.total_targets, 1)
        st.resent_updates = self.resent
        st.late_plans = sum(self.late)
        st.stopped_steps = sum(self.stopped)
        late = ", ".join(f"/{ns} {n}" for ns, n in zip(self.fleet, self.late)) if self.mode == "realtime" else ""
        sep = "" if not math.isfinite(self.min_separation) else f"min separation {self.min_separation:.2f} m"
        gone = "; ".join(f"/{self.fleet[k]} lost at {t_lost:g} s" for k, t_lost in sorted(self.lost.items())
                         if not self.flying(k, self.t))
        st.message = "; ".join(x for x in (message, sep, gone, f"{self.rejected} commands rejected" if self.rejected
                                           else "", f"late plans {late}" if late else "",
                                           f"{sum(self.stopped)} steps stopped by the command timeout"
                                           if sum(self.stopped) else "") if x)
        self.pub_status.publish(st)

    def on_stop(self, reason: str) -> None:
        if self.started and not self.finished:
            self.publish_status(f"{self.get_name()}: {reason} at t = {self.t:.1f} s", MissionStatus.STATE_STOPPED)
            self.pub_status.wait_for_all_acked(Duration(seconds=0.3))

    def health(self) -> Health:
        h = Health("himos_sim")
        h.value("vehicles", len(self.sims))
        h.value("state", "finished" if self.finished else "running" if self.started else "starting")
        h.value("t", float(self.t))
        h.value("sampled", f"{self.sampled} / {self.world.total_targets}")
        h.value("min_separation_m", self.min_separation if math.isfinite(self.min_separation) else "n/a")
        h.value("rejected_commands", self.rejected)
        h.value("resent_updates", self.resent)
        if self.mode == "realtime":
            for ns, n_late, n_stop in zip(self.fleet, self.late, self.stopped):
                h.value(f"late_plans_{ns}", n_late)
                h.value(f"stopped_steps_{ns}", n_stop)
        if self._stall and not self.finished:
            h.raise_to(WARN, self._stall)
        if not self.started:
            h.value("waiting_for", "; ".join(self.start_blockers()) or "nobody")
        return h


def main(args=None) -> int:
    return run_node(FleetSimNode, "himos_fleet_sim_node", args)


if __name__ == "__main__":
    sys.exit(main())
