"""``himos_channel``: a fleet over an acoustic link in the node graph (issue 38, fleet mode ``channel``).

The node-graph twin of :class:`himos_sim.runner.fleet_link.FleetLink` in
:func:`himos_sim.runner.fleet.run_fleet`'s ``channel`` mode: there is no one belief.  In
simulation this node hosts, for every vehicle, its onboard fusion of its own sensors into a
belief of its own, and the acoustic link between the vehicles (himos_sim/channel.py: range,
serialisation, propagation delay, frame loss).  On a real vehicle the per-vehicle half would be
the vehicle's own belief mapper and its modem driver, and the channel would be the sea: that is
the deployment split; here the channel is part of the simulated world, so it lives in himos_sim.

Subscribes every vehicle's /auvK/himos/observations/fls, /flc and /auvK/himos/dlc, as the fleet's
belief mapper does (its machinery: himos_planning/nodes/belief_mapper_node.py), and the intents
on /himos/fleet/intent.  An update at t is complete with every sensing vehicle's FLS, FLC and DLC
at t and, for t > 0, the intent of step t - dt of each of them.  Then, in run_fleet's order:

1. each such intent (one without a directive says nothing) is queued on its vehicle's link with
   the vehicle's position at t - dt (the DLC pose of the previous update: float64, exact);
2. each sensing vehicle fuses its own FLS, FLC and DLC into its own belief (Eq. 3, as a lone
   vehicle) and queues their evidence summaries (belief/evidence.py);
3. for t > 0 every live link sends what it can by t (ranges from each vehicle's position at t, a
   lost one's last);
4. every frame that has arrived by t is merged (each vehicle's EvidenceLedger and known intents);
5. for every sensing vehicle K it publishes, under /auvK:
       himos/belief/state    himos_msgs/BeliefState of its merged belief (its own + what it heard)
       himos/fleet/heard     himos_msgs/FleetHeard: the others' last known intents and positions
       himos/belief/substrate, /coral, /entropy   its merged belief's grids, every grid_period s
   and answers the lockstep graph.

An update the simulator sends again is answered with the same messages, never fused or sent
twice.  Parameters: map, params_file, vehicles (namespaces), starts (x, y, yaw per vehicle,
flat: the others' positions before anything is heard), lose, seed (the channel's generator is
seeded with the mission seed, as in run_fleet), channel (a preset, ``micromodem:0.3``: required),
grid_period.  The link is built exactly as run_fleet builds it, so the graph flies what
``himos run --fleet-mode channel`` flies (tests/test_fleet_graph.py).
"""
from __future__ import annotations

import math
import sys

from nav_msgs.msg import OccupancyGrid

from himos_core.observations import SensorUpdate
from himos_core.ros import topics as T
from himos_core.ros.common import LATEST, RELIABLE, ParameterError, run_node
from himos_core.ros.convert import MessageError, from_time, to_time
from himos_core.sensors import flc_model, fls_model
from himos_msgs.msg import BeliefState, FleetHeard, FleetIntent
from himos_planning.belief import Belief
from himos_planning.belief.evidence import merged_belief
from himos_planning.nodes.belief_mapper_node import BeliefMapperNode
from himos_planning.nodes.convert import belief_to_msg, heard_to_msg, intent_from_msg
from himos_sim.channel import parse_channel
from himos_sim.runner.fleet_link import FleetLink

NODE = "himos_channel"


class ChannelNode(BeliefMapperNode):
    """Each vehicle's own belief and the acoustic link between them (module docstring)."""

    SECTIONS = ("world", "vehicle", "sensors", "belief", "fleet", "local_planner")

    def __init__(self, **kwargs):
        super().__init__(NODE, **kwargs)
        self.create_subscription(FleetIntent, T.FLEET_INTENT.rel, self.on_intent, RELIABLE)

    # -- the mapper's hooks ----------------------------------------------------------------------
    def _setup(self) -> None:
        self.declare_parameter("channel", "")
        self.declare_parameter("seed", 0)
        self.declare_parameter("starts", [0.0])
        spec = str(self.get_parameter("channel").value)
        if not spec:
            raise ParameterError("parameter 'channel' (the acoustic link's preset, e.g. micromodem:0.3) is required")
        try:
            preset = parse_channel(spec)
        except ValueError as exc:
            raise ParameterError(f"parameter 'channel': {exc}") from None
        if not self.fleet:
            raise ParameterError("parameter 'vehicles' must name the fleet's namespaces: the link is between vehicles")
        n = len(self.fleet)
        flat = [float(v) for v in self.get_parameter("starts").value]
        if len(flat) != 3 * n or not all(math.isfinite(v) for v in flat):
            raise ParameterError(f"parameter 'starts' must be 3 finite numbers per vehicle ({3 * n}), got {flat!r}")
        starts = [flat[3 * k: 3 * k + 3] for k in range(n)]
        self.seed = int(self.get_parameter("seed").value)
        p = self.params
        # exactly as run_fleet builds it (runner/fleet.py): the same link, seed and figures
        self.link = FleetLink(preset, self.seed, n, self.grid, p.belief, starts, p.fleet.route_discount,
                              p.vehicle.dt, p.vehicle.v_max, p.local_planner.n_exec)
        self.own = [Belief(self.grid, p.belief, fls_model(p), flc_model(p)) for _ in range(n)]
        self.merged = list(self.own)                 # what each vehicle plans on (before anything is heard: its own)
        self.positions = [list(s[:2]) for s in starts]   # each vehicle's position at the last update it sensed
        self._last_out: list = []                    # (publisher, message) of the last update, for a resend

    def _outputs(self) -> dict:
        self.pub_state, self.pub_heard, self.pub_grids = [], [], []
        writers = {}
        for ns in self.fleet:
            state = self.create_publisher(BeliefState, T.BELIEF_STATE.under(ns), LATEST)
            heard = self.create_publisher(FleetHeard, T.FLEET_HEARD.under(ns), LATEST)
            grids = tuple(self.create_publisher(OccupancyGrid, topic.under(ns), LATEST)
                          for topic in (T.BELIEF_SUBSTRATE, T.BELIEF_CORAL, T.BELIEF_ENTROPY))
            self.pub_state.append(state)
            self.pub_heard.append(heard)
            self.pub_grids.append(grids)
            writers[T.BELIEF_STATE.under(ns)] = state
            writers[T.FLEET_HEARD.under(ns)] = heard
            for topic, pub in zip((T.BELIEF_SUBSTRATE, T.BELIEF_CORAL, T.BELIEF_ENTROPY), grids):
                writers[topic.under(ns)] = pub
        return writers

    def _extra_needs(self) -> list[str]:
        return [T.FLEET_INTENT.name]

    def _needed(self, t: float) -> set:
        """Every sensing vehicle's sensors at ``t`` and, after the start, its intent of t - dt
        (a vehicle senses at t if it flew step t - dt: that step's intent exists)."""
        parts = super()._needed(t)
        if t > 1e-9:
            parts |= {(v, "intent") for v in self.sensing(t)}
        return parts

    def _fuse(self, t: float, parts: dict) -> None:
        link, up = self.link, self.sensing(t)
        if t > 1e-9:
            for v in up:            # (1) step t - dt's intents, at t - dt's positions (run_fleet: after control)
                intent = parts[(v, "intent")]
                if intent.directive is not None:
                    link.queue_intent(v, intent.t, intent.directive, self.positions[v])
        for v in up:                # (2) own sensors into own belief, summaries queued
            update = SensorUpdate(parts[(v, "fls")], parts[(v, "flc")], parts[(v, "dlc")])
            self.own[v].update(update)
            link.queue_update(v, update, self.own[v])
            self.positions[v] = [float(update.dlc.pose[0]), float(update.dlc.pose[1])]
        if t > 1e-9:                # (3) run_fleet transmits after every sense but the first
            link.transmit(t, self.positions, [v in up for v in range(len(self.fleet))])
        link.deliver(t)             # (4) what has arrived by t, before anyone plans step t
        out = []
        for v in up:                # (5)
            self.merged[v] = link.belief(v, self.own[v])
            out += [(self.pub_state[v], belief_to_msg(self.merged[v])),
                    (self.pub_heard[v], heard_to_msg(t, v, link.known[v]))]
        for pub, msg in out:
            pub.publish(msg)
        self._last_out = out

    def _answer_resend(self, t: float) -> None:
        for pub, msg in self._last_out:
            pub.publish(msg)

    def _grid_outputs(self) -> list:
        return list(zip(self.merged, self.pub_grids))

    # -- the intents -----------------------------------------------------------------------------
    def on_intent(self, msg: FleetIntent) -> None:
        try:
            intent = intent_from_msg(msg)
            if not 0 <= intent.vehicle < len(self.fleet):
                raise MessageError(f"intent of vehicle {intent.vehicle}, but the fleet has vehicles "
                                   f"0..{len(self.fleet) - 1}")
        except MessageError as exc:
            return self._reject("fleet intent", exc)
        # step t's intent completes the update at t + dt (the same stamp as the simulator's)
        t = from_time(to_time(intent.t + self.params.vehicle.dt))
        if self.fused_t is not None and t <= self.fused_t:
            return                  # a planner answering a resend: already sent, never twice
        self._pending.setdefault(t, {})[(intent.vehicle, "intent")] = intent
        self._try_fuse(t)

    def health(self):
        h = super().health()
        for key, value in self.link.stats().items():
            h.value(f"link_{key}", value)
        return h


def main(args=None) -> int:
    return run_node(ChannelNode, NODE, args)


if __name__ == "__main__":
    sys.exit(main())
