"""``local_planner``: the 2 Hz planner node - HIMoS's receding-horizon local planner, or a baseline.

On every update (a /himos/belief/state and a /himos/odom with the same stamp) it asks the planner
for the command of the step and publishes it on /himos/cmd_vel (geometry_msgs/TwistStamped, body
frame, stamped with the mission time of the step it is for).
With ``planner: himos`` (default) that is :class:`himos_planning.hierarchy.HimosPlanner`: a new
local plan every N_exec steps, and a call of the /himos/plan_global service when v_next is
reached (or its T_local has run out), carrying every region reached so far.  ``boustrophedon``,
``mcts``, ``mcts_cheap`` and ``with_prior`` run the baselines through the same topics (With
Prior reads the ground truth from the map file, as its definition requires).

``mode: lockstep`` (default): the command of each update is computed on that update; an update
seen again (the simulator's resend) is answered with the same command, never planned twice.
``mode: realtime``: the planner runs ``lookahead`` steps ahead of the updates in a worker thread
(realtime.py), so the command of a step is sent before the step starts; a local solve
that would be late is cut at its deadline (LocalPlan.degraded).

In a fleet (parameters ``vehicles``, ``vehicle_index``: issue 38) the planner allocates around the
others' intents and keeps its distance from them (himos_planning/fleet.py TeamView: their intents on
/himos/fleet/intent and their odometry).  With ``channel`` (a lockstep fleet over an acoustic link)
it hears of the others only what crossed the link: its own /auvK/himos/fleet/heard (himos_channel's
FleetHeard) and its own merged belief, and a step waits for its belief, odometry and heard message
of that step (ChannelView); it still publishes its intent, which himos_channel sends over the link.

Publishes, besides the command:
    /himos/local/plan        himos_msgs/LocalPlan: trajectory, controls, solver status, time, iterations
    /himos/local/path        nav_msgs/Path of the same plan
    /himos/global/directive  himos_msgs/GlobalDirective, the directive being followed
    /himos/markers           visualization_msgs/MarkerArray: FLS and FLC sectors, DLC footprint,
                             global route and v_next, sampling candidates (Foxglove / RViz)

If the global planner does not answer within ``global_timeout`` seconds (e.g. it is being
restarted), the local planner continues on information alone and asks again 20 s later.  Within
that time a request left unanswered for ``RESEND_AFTER`` (2 s, global_client.py) is sent again: a reply lost in
transport is answered from the global planner's cache, so the directive is still the one planned
once (lockstep runs stay equal to batch runs).

**Safe stop** (issue 25).  The node sends only valid commands: a planner call that fails is
answered with zero velocity, and in real time a planner that has sent no valid command for
N_exec steps gets zero velocity commanded in its place, counted and logged
(himos_planning/safety.py).  When the node stops for any reason it can see (SIGINT, SIGTERM,
SIGHUP, the launcher's death: himos_core/ros/common.py ``run_node``), it first commands zero
velocity for every step it had commanded ahead and the next one, and waits (up to 0.3 s) until
the readers have them.  /diagnostics: solve time p50/p95, late and degraded plans, belief age,
zero commands (himos_core/health.py).
"""
from __future__ import annotations

import math
import sys
import threading
import time

import numpy as np
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.duration import Duration
from visualization_msgs.msg import MarkerArray

from himos_core.ros.params import ALL_SECTIONS, declare_params
from himos_core.planner_api import HierarchicalPlanner, MissionContext
from himos_core.ros import topics as T
from himos_core.ros.common import (HimosNode, LATEST, RELIABLE, BackgroundSpin, ParameterError,
                                   resolve_map_path, run_node)
from himos_core.ros.convert import (BASE_FRAME, MessageError, from_pose, from_time, to_time,
                                    vehicle_frame)
from himos_core.health import Growth, Health, Recent, percentile
from himos_core.ros.diagnostics import NodeDiagnostics
from himos_core.ros.lockstep import GraphMember, fleet_member
from himos_core.world.map_io import load_map
from himos_msgs.msg import BeliefState, FleetHeard, FleetIntent, GlobalDirective, LocalPlan, MissionStatus
from himos_msgs.srv import PlanGlobal
from himos_planning.fleet import ChannelView, TeamStep, TeamView, intent_of, parse_lost
from himos_planning.hierarchy import HimosPlanner
from himos_planning.nodes.global_client import ServiceGlobal
from himos_planning.nodes.markers import planner_markers
from himos_planning.nodes.convert import (belief_from_msg, directive_to_msg, heard_from_msg, intent_from_msg,
                                         intent_to_msg, local_plan_to_msgs)
from himos_planning.planners import PLANNERS, make_planner
from himos_planning.realtime import AheadDriver, step_fn
from himos_planning.safety import CommandGuard, GuardedPlanner


ACK_WAIT = 0.3     # s the safe stop waits for its zero commands to be acknowledged
class LocalPlannerNode(HimosNode):
    def __init__(self, **kwargs):
        super().__init__("local_planner", **kwargs)
        self.declare_parameter("planner", "himos")
        self.declare_parameter("map", "easy_01")
        self.declare_parameter("budget", 2000.0)
        self.declare_parameter("seed", 0)
        self.declare_parameter("params_file", "")
        self.declare_parameter("global_timeout", 15.0)
        self.declare_parameter("mode", "lockstep")
        self.declare_parameter("lookahead", 0)   # realtime: steps planned ahead; 0 = N_exec
        self.declare_parameter("vehicles", [""])
        self.declare_parameter("vehicle_index", -1)
        self.declare_parameter("lose", [""])
        self.declare_parameter("channel", "")     # a fleet over an acoustic link (issue 38): its preset
        name = self.get_parameter("planner").value
        if name not in PLANNERS:
            raise ParameterError(f"parameter 'planner' must be one of {sorted(PLANNERS)}, got {name!r}")
        self.budget = float(self.get_parameter("budget").value)
        if not (math.isfinite(self.budget) and self.budget > 0):
            raise ParameterError(f"parameter 'budget' must be a positive number of seconds, got {self.budget}")
        self.params = declare_params(self, tuple(s for s in ALL_SECTIONS if s != "frames"))
        self.mode = self.get_parameter("mode").value
        if self.mode not in ("lockstep", "realtime"):
            raise ParameterError(f"parameter 'mode' must be 'lockstep' or 'realtime', got {self.mode!r}")
        self.lookahead = int(self.get_parameter("lookahead").value) or self.params.local_planner.n_exec
        if self.lookahead < 1:
            raise ParameterError(f"parameter 'lookahead' must be a number of steps >= 1, got {self.lookahead}")
        self.driver: AheadDriver | None = None
        self._last_cmd: TwistStamped | None = None
        self.world = load_map(resolve_map_path(self.get_parameter("map").value))
        self.seed = int(self.get_parameter("seed").value)
        timeout = float(self.get_parameter("global_timeout").value)
        if name == "himos":
            self.backend = ServiceGlobal(self, timeout)
            self.planner = HimosPlanner(backend_factory=lambda ctx: self.backend)
        else:
            self.planner = make_planner(name)
        self.planner_name = name
        self.team = self._fleet_view()
        self._last_intent = None
        self._t_step = 0.0
        self._belief: BeliefState | None = None
        self._odom: Odometry | None = None
        self._last_t = -1.0
        self._started = False
        self._n_plans = 0
        self._n_directives = 0
        self.steps = 0
        self.rejected = 0
        self.guard = CommandGuard(self.params.local_planner.n_exec)
        self._send_lock = threading.Lock()
        self._halted = False                    # stopped: only the safe stop's zero commands go out
        self._last_sent_k: int | None = None
        self._belief_at: float | None = None    # wall time the latest belief arrived
        self._status: MissionStatus | None = None
        self._late = Growth()
        self._degraded, self._zeros = Recent(), Recent()
        self._overdue_since: int | None = None

        # The control callback waits for the global planner's reply, so the client lives on a
        # helper node whose own executor receives it (common.BackgroundSpin says why not threads).
        self._client_spin = BackgroundSpin(self.helper_node("local_planner_global_client"))
        self.client = self._client_spin.node.create_client(PlanGlobal, T.PLAN_GLOBAL.rel)
        self.create_subscription(BeliefState, T.BELIEF_STATE.rel, self.on_belief, LATEST)
        self.create_subscription(Odometry, T.ODOM.rel, self.on_odom, LATEST)
        self.pub_cmd = self.create_publisher(TwistStamped, T.CMD_VEL.rel, RELIABLE)
        self.pub_plan = self.create_publisher(LocalPlan, T.LOCAL_PLAN.rel, RELIABLE)
        self.pub_path = self.create_publisher(Path, T.LOCAL_PATH.rel, RELIABLE)
        self.pub_directive = self.create_publisher(GlobalDirective, T.GLOBAL_DIRECTIVE.rel, LATEST)
        self.pub_markers = self.create_publisher(MarkerArray, T.MARKERS.rel, RELIABLE)
        member, nm = fleet_member(self) if self.team is not None else (None, lambda topic: topic.name)
        writers = {nm(T.CMD_VEL): self.pub_cmd, nm(T.LOCAL_PLAN): self.pub_plan, nm(T.LOCAL_PATH): self.pub_path,
                   nm(T.GLOBAL_DIRECTIVE): self.pub_directive, nm(T.MARKERS): self.pub_markers}
        if name == "himos":
            writers[nm(T.PLAN_GLOBAL)] = self.client
        needs = [nm(T.BELIEF_STATE), nm(T.ODOM)]
        if isinstance(self.team, ChannelView):
            # over the link: what this vehicle heard by each step, nothing else of the others
            self.pub_intent = self.create_publisher(FleetIntent, T.FLEET_INTENT.rel, RELIABLE)
            writers[nm(T.FLEET_INTENT)] = self.pub_intent
            self.create_subscription(FleetHeard, T.FLEET_HEARD.rel, self.on_heard, LATEST)
            needs.append(nm(T.FLEET_HEARD))
        elif self.team is not None:
            # the others' intents and poses (TeamView): what this vehicle's step waits for besides its own
            self.pub_intent = self.create_publisher(FleetIntent, T.FLEET_INTENT.rel, RELIABLE)
            writers[nm(T.FLEET_INTENT)] = self.pub_intent
            self.create_subscription(FleetIntent, T.FLEET_INTENT.rel, self.on_intent, RELIABLE)
            for j, ns in enumerate(self.fleet):
                if j != self.team.k:
                    self.create_subscription(Odometry, T.ODOM.under(ns), lambda m, j=j: self.on_team_odom(j, m), LATEST)
                    needs.append(T.ODOM.under(ns))
            needs.append(nm(T.FLEET_INTENT))
        self.graph = GraphMember(self, needs, writers, name=member)
        # Late plans are the simulator's count (for /diagnostics only; not part of the handshake).
        self.create_subscription(MissionStatus, T.MISSION_STATUS.rel, self.on_status, RELIABLE)
        self.diagnostics = NodeDiagnostics(self, self.health)
        self.get_logger().info(f"planner {name} on {self.world.name}, budget {self.budget:.0f} s")

    def destroy_node(self) -> None:
        if self.driver is not None:
            self.driver.stop(timeout=2.0)
        self._client_spin.stop()
        super().destroy_node()

    # -- safe stop and health ----------------------------------------------------------------
    def on_stop(self, reason: str) -> None:
        """Zero velocity for every step commanded ahead and the next one, before the node goes
        (module docstring); run by run_node while the graph is still up."""
        if self.driver is not None:
            self.driver.stop(timeout=0)      # the worker publishes nothing more
        with self._send_lock:
            self._halted = True
            if not self._started:
                return
            dt = self.params.vehicle.dt
            k_now = int(round(self._last_t / dt))
            k_last = self._last_sent_k if self._last_sent_k is not None else k_now - 1
            first = k_now if self.mode == "realtime" else k_last + 1
            steps = range(first, max(k_now, k_last + 1) + 1)
            for k in steps:
                self._publish_cmd(k * dt, np.zeros(3))
        t0 = time.monotonic()
        # DDS sends at once; an acknowledgement may wait for the writer's next heartbeat, so the
        # wait is short (the zero commands reached the simulator and the bag in every test).
        acked = self.pub_cmd.wait_for_all_acked(Duration(seconds=ACK_WAIT))
        self.get_logger().warning(f"safe stop ({reason}): zero velocity commanded for t = "
                                  f"{steps[0] * dt:.1f} .. {steps[-1] * dt:.1f} s; "
                                  + (f"acknowledged by its {self.pub_cmd.get_subscription_count()} readers in "
                                     f"{time.monotonic() - t0:.3f} s" if acked else
                                     f"sent to {self.pub_cmd.get_subscription_count()} readers (not all acknowledged "
                                     f"within {ACK_WAIT} s)"))

    def on_status(self, msg: MissionStatus) -> None:
        self._status = msg
        self._late.update(msg.late_plans)

    def _running(self) -> bool:
        st = self._status
        return self._started and (st is None or st.state == MissionStatus.STATE_RUNNING) \
            and self._last_t < self.budget - 1e-9

    def health(self) -> Health:
        h = Health("local_planner")
        h.value("planner", self.planner_name)
        h.value("mode", self.mode)
        h.value("t", float(max(self._last_t, 0.0)))
        h.value("commands", self.steps)
        solves = list(getattr(getattr(self.planner, "timings", None), "local_solve_s", []) or [])[-60:]
        h.value("solves", len(getattr(getattr(self.planner, "timings", None), "local_solve_s", []) or []))
        p50 = percentile(solves, 50)
        h.check("solve_p50_s", p50, "local solve p50 [s]")
        h.check("solve_p95_s", percentile(solves, 95), "local solve p95 [s] (last 60)")
        st = self._status
        h.value("late_plans", st.late_plans if st is not None else 0)
        h.check("late_recent", self._late.count(), "late plans in 10 s")
        plans = getattr(self.planner, "plans", []) if isinstance(self.planner, HierarchicalPlanner) else []
        h.value("degraded_plans", sum(1 for _, p in list(plans) if getattr(p, "degraded", False)))
        h.check("degraded_recent", self._degraded.count(), "degraded plans in 10 s")
        age = None if self._belief_at is None else time.monotonic() - self._belief_at
        h.check("belief_age_s", age, "belief age [s]", graded=self._running())
        h.value("zero_commands", self.guard.zero_commands)
        h.check("zero_commands_recent", self._zeros.count(), "zero commands (no valid plan) in 10 s")
        if self.guard.last_problem:
            h.value("last_problem", self.guard.last_problem)
        if self.planner_name == "himos":
            h.value("global_failures", self.backend.failures)
            h.value("global_resends", self.backend.resends)
        if self.driver is not None:
            h.value("restarts_behind", self.driver.stats.behind)
        return h

    def _zero_commanded(self, t: float, why: str) -> None:
        """A zero command goes out in place of the planner's (CommandGuard): count it, say so (the
        first of a run of them, then every 20th)."""
        first = self._zeros.count() == 0
        self._zeros.add()
        if first or self.guard.zero_commands % 20 == 0:
            self.get_logger().error(f"zero velocity commanded for t = {t:.1f} s ({self.guard.zero_commands} so far): "
                                    f"{why}")

    # -- a fleet (issue 38) --------------------------------------------------------------------
    def _fleet_view(self) -> TeamView | ChannelView | None:
        """This vehicle's view of the fleet, or None for a lone vehicle (parameters vehicles,
        vehicle_index; with ``channel``, the view over the acoustic link)."""
        self.fleet = [str(ns).strip("/") for ns in self.get_parameter("vehicles").value if str(ns).strip("/")]
        k = int(self.get_parameter("vehicle_index").value)
        channel = str(self.get_parameter("channel").value)
        if channel and (not self.fleet or self.mode != "lockstep"):
            raise ParameterError(f"parameter 'channel' ({channel}) is a lockstep fleet's acoustic link: it needs "
                                 f"'vehicles' and 'vehicle_index', and mode 'lockstep' (got {self.mode!r})")
        if not self.fleet and k == -1:
            return None
        if not 0 <= k < len(self.fleet):
            raise ParameterError(f"parameter 'vehicle_index' must index the {len(self.fleet)} namespaces of "
                                 f"'vehicles', got {k}")
        if self.get_namespace().strip("/") != self.fleet[k]:
            raise ParameterError(f"vehicle {k} of the fleet is /{self.fleet[k]}, but this node runs in "
                                 f"{self.get_namespace()}")
        try:
            lost = parse_lost(self.get_parameter("lose").value, len(self.fleet))
        except ValueError as exc:
            raise ParameterError(f"parameter 'lose': {exc}") from None
        if channel:
            p = self.params
            return ChannelView(k, len(self.fleet), p.fleet.route_discount, p.vehicle.dt, p.vehicle.v_max,
                               p.local_planner.n_exec, self.planner)
        return TeamView(k, len(self.fleet), self.params.fleet.route_discount, self.params.vehicle.dt, self.planner,
                        lost=lost, realtime=self.mode == "realtime")

    def on_intent(self, msg: FleetIntent) -> None:
        try:
            intent = intent_from_msg(msg)
        except MessageError as exc:
            self.rejected += 1
            self.get_logger().warning(f"rejected fleet intent: {exc}")
            return
        self.team.add_intent(intent)
        self._try_step(resend=False)

    def on_heard(self, msg: FleetHeard) -> None:
        try:
            t, receiver, known = heard_from_msg(msg)
            if receiver != self.team.k:
                raise MessageError(f"heard by vehicle {receiver}, but this is vehicle {self.team.k}")
        except MessageError as exc:
            self.rejected += 1
            self.get_logger().warning(f"rejected fleet heard: {exc}")
            return
        self.team.add_heard(t, known)
        self._try_step(resend=False)

    def on_team_odom(self, j: int, msg: Odometry) -> None:
        try:
            self.team.add_pose(j, from_time(msg.header.stamp), from_pose(msg.pose.pose))
        except MessageError as exc:
            self.rejected += 1
            self.get_logger().warning(f"rejected odometry of vehicle {j}: {exc}")
            return
        self._try_step(resend=False)

    def frame(self, name: str) -> str:
        """The vehicle's own frame ``name`` (a fleet's: auv0/base_link, REP-105 per vehicle)."""
        return vehicle_frame(name, self.fleet[self.team.k] if self.team is not None else "")

    def _publish_intent(self, t: float, new_visits) -> None:
        if self.team is not None:
            self._last_intent = intent_to_msg(intent_of(self.planner, self.team.k, t, new_visits))
            self.pub_intent.publish(self._last_intent)

    # -- inputs ------------------------------------------------------------------------------
    def on_belief(self, msg: BeliefState) -> None:
        self._belief = msg
        self._belief_at = time.monotonic()
        self._try_step()

    def on_odom(self, msg: Odometry) -> None:
        self._odom = msg
        self._try_step()

    def _try_step(self, resend: bool = True) -> None:
        """Plan the step of the latest update once everything it needs is here; ``resend``: an
        update seen again (belief or odometry, the simulator's resend) is answered with the same
        command - a fleet's intents and poses only complete an update, they never resend one."""
        if self._belief is None or self._odom is None:
            return
        t = from_time(self._belief.header.stamp)
        if from_time(self._odom.header.stamp) != t:
            return
        if t <= self._last_t:
            if resend and t == self._last_t and self._last_cmd is not None and self.mode == "lockstep":
                if self._last_intent is not None:
                    self.pub_intent.publish(self._last_intent)   # a fleet: the intent the others wait for
                self.pub_cmd.publish(self._last_cmd)   # a resend: the same answer, not a new plan
                self.graph.answered(t)
            return
        if self.team is not None and t < self.budget - 1e-9 and not self.team.ready(t):
            return      # the vehicles before this one have not planned this step yet (TeamView), or
            # over a link: what this vehicle heard by this step has not come (ChannelView)
        self._last_t = t
        if t >= self.budget - 1e-9:
            self.graph.answered(t)
            return  # the final update of the mission needs no command
        try:
            pose = from_pose(self._odom.pose.pose)
            belief = belief_from_msg(self._belief, self.params, self.world.grid)
        except MessageError as exc:
            self.rejected += 1
            self.get_logger().warning(f"rejected update at t = {t:.1f} s: {exc}; holding still")
            self.guard.zero_sent(f"rejected update: {exc}")
            self._zeros.add()
            self._publish_intent(t, ())
            self._send(t, np.zeros(3))
            return
        if not self._started:
            truth = self.world if self.planner.needs_ground_truth else None
            self.planner.reset(MissionContext(self.world.grid, self.params, pose, self.budget, self.seed, truth=truth))
            if self.team is not None:
                self.team.link(lambda: self._t_step, service=self.backend if self.planner_name == "himos" else None)
            self._started = True
        if self.mode == "realtime":
            self._realtime_update(t, pose, belief)
            return
        self.graph.busy(f"planning t = {t:.1f} s")
        k = int(round(t / self.params.vehicle.dt))
        n_visits = 0
        if self.team is not None:
            self.team.catch_up(t)
            self._t_step, n_visits = t, len(self.team.visits)
        u, why = self.guard.command(lambda: self.planner.control(t, pose, belief), k)
        if why is not None:
            self._zero_commanded(t, why)
        if self.team is not None:
            self._publish_intent(t, self.team.visits[n_visits:])
        self._send(t, u)
        self.steps += 1
        self._publish_planner_state(t, pose)

    def _send(self, t: float, u: np.ndarray) -> None:
        with self._send_lock:
            if self._halted:
                return
            self._publish_cmd(t, u)
        if self.mode == "lockstep":
            self.graph.answered(t)

    def _publish_cmd(self, t: float, u: np.ndarray) -> None:
        cmd = TwistStamped()
        cmd.header.stamp = to_time(t)
        cmd.header.frame_id = self.frame(BASE_FRAME)
        cmd.twist.linear.x, cmd.twist.linear.y, cmd.twist.angular.z = float(u[0]), float(u[1]), float(u[2])
        self.pub_cmd.publish(cmd)
        self._last_cmd = cmd
        k = int(round(t / self.params.vehicle.dt))
        self._last_sent_k = k if self._last_sent_k is None else max(self._last_sent_k, k)

    # -- real time ---------------------------------------------------------------------------
    def _realtime_update(self, t: float, pose: np.ndarray, belief) -> None:
        dt = self.params.vehicle.dt
        if self.driver is None:
            planner = self.planner if self.team is None else \
                TeamStep(self.planner, self.team, self._publish_intent, lambda t: setattr(self, "_t_step", t))
            planner = GuardedPlanner(planner, self.guard, dt, self._zero_commanded)
            self.driver = AheadDriver(planner, step_fn(), dt, self.lookahead, self.budget, self._send_ahead)
        elif self.driver.error is not None:
            raise RuntimeError(f"planner failed in the real-time worker: {self.driver.error!r}")
        self.driver.update(t, pose, belief)
        k = int(round(t / dt))
        if self.guard.overdue(k):
            # No valid command for N_exec steps up to this one (safety.py): zero, counted, said.
            last = self.guard.last_valid_k
            why = f"no valid plan for {k - last} steps (last valid command for t = {last * dt:.1f} s)"
            self.guard.zero_sent(why)
            self._zero_commanded(t, why)
            self._send(t, np.zeros(3))
        self.graph.answered(t)

    def _send_ahead(self, t: float, u: np.ndarray) -> None:
        """The worker's command for the step at ``t`` (sent before that step starts)."""
        self._send(t, u)
        self.steps += 1
        self._publish_planner_state(t, self.driver.latest_pose)

    # -- outputs -----------------------------------------------------------------------------
    def _publish_planner_state(self, t: float, pose: np.ndarray) -> None:
        if not isinstance(self.planner, HierarchicalPlanner):
            return
        plans, directives = self.planner.plans, self.planner.directives
        if len(directives) > self._n_directives:
            self._n_directives = len(directives)
            self.pub_directive.publish(directive_to_msg(directives[-1][1], t))
        if len(plans) > self._n_plans:
            self._n_plans = len(plans)
            plan = plans[-1][1]
            if getattr(plan, "degraded", False):
                self._degraded.add()
            msg, path = local_plan_to_msgs(plan, t, self.params.local_planner.n_exec, self.params.vehicle.dt)
            self.pub_plan.publish(msg)
            self.pub_path.publish(path)
            self.pub_markers.publish(planner_markers(t, pose, self.planner, self.params.sensors, self.frame))


def main(args=None) -> int:
    return run_node(LocalPlannerNode, "local_planner", args)


if __name__ == "__main__":
    sys.exit(main())
