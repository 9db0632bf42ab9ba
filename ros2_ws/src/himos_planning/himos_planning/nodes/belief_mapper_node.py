"""``belief_mapper``: fuses the scouting observations and DLC samples into the belief (Sec. II-B).

Subscribes: /himos/observations/fls, /himos/observations/flc (ScoutingObservation), /himos/dlc;
in a fleet (parameter ``vehicles``: the vehicles' namespaces, issue 38) those of every vehicle,
/auv0/himos/observations/fls, ..., fused into one belief, vehicle by vehicle in the fleet's order.
Publishes:
    /himos/belief/state      himos_msgs/BeliefState: the full-precision log-odds and history mask,
                             one per 0.5 s update, for the planner nodes (transient local, so a
                             late or restarted planner gets the latest).  This message, not a
                             shared object, is the planners' input in every deployment.
    /himos/belief/substrate  nav_msgs/OccupancyGrid of B^S, values 0..100 (transient local)
    /himos/belief/coral      nav_msgs/OccupancyGrid of P(c=1 | z)
    /himos/belief/entropy    nav_msgs/OccupancyGrid of the target entropy, 100 = 1 bit
The grids are row-major from the origin cell with the map's resolution and origin, published every
``grid_period`` seconds of mission time (default 5 s: at 2 Hz three 40 000-cell grids would be
240 MB per recorded 2000 s mission).

The three sensors of one update are fused in the batch runner's order (FLS, FLC, DLC) once all
three with the same stamp have arrived.  An update the simulator sends again (lockstep resend,
himos_core/ros/lockstep.py) is not fused twice: the belief of that stamp is published again instead, so
a planner that missed it gets it.  After each fused update the node answers on
/himos/graph/state.  A malformed message (length mismatch, cell outside the
map, non-finite distance, ...) is dropped with a logged reason; the belief is never touched by it.
/diagnostics: updates fused, update lag (wall seconds from the first part of an update arriving to
its belief going out), rejected messages and dropped updates (himos_core/health.py).
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
from nav_msgs.msg import OccupancyGrid

from himos_core.ros.params import declare_params
from himos_core.ros import topics as T
from himos_core.ros.common import HimosNode, LATEST, RELIABLE, ParameterError, resolve_map_path, run_node
from himos_core.ros.convert import MessageError, dlc_from_msg, observation_from_msg, occupancy_grid, to_time
from himos_core.health import Health, Recent
from himos_core.ros.diagnostics import NodeDiagnostics
from himos_core.ros.lockstep import GraphMember
from himos_core.sensors import flc_model, fls_model
from himos_core.world.map_io import load_map
from himos_msgs.msg import BeliefState, DlcSample, ScoutingObservation
from himos_planning.belief import Belief, occupancy_values
from himos_planning.fleet import parse_lost
from himos_planning.nodes.convert import belief_to_msg


class BeliefMapperNode(HimosNode):
    """The fleet's (or the lone vehicle's) one belief (module docstring).  What an update needs,
    how a complete one is fused and published, and how a resend is answered are hooks
    (:meth:`_setup`, :meth:`_outputs`, :meth:`_extra_needs`, :meth:`_needed`, :meth:`_fuse`,
    :meth:`_answer_resend`, :meth:`_grid_outputs`),
    so that himos_sim's channel node (the fleet over an acoustic link) fuses each vehicle's own
    sensors with this node's machinery: the same parsing, resend handling and lockstep answers."""

    #: the parameter file's sections the node declares
    SECTIONS = ("world", "vehicle", "sensors", "belief")

    def __init__(self, node_name: str = "belief_mapper", **kwargs):
        super().__init__(node_name, **kwargs)
        self.declare_parameter("map", "easy_01")
        self.declare_parameter("params_file", "")
        self.declare_parameter("grid_period", 5.0)
        self.declare_parameter("vehicles", [""])
        self.declare_parameter("lose", [""])
        self.params = declare_params(self, self.SECTIONS)
        # Only the map's geometry is used: the mapper never sees the ground truth.
        self.grid = load_map(resolve_map_path(self.get_parameter("map").value)).grid
        self.grid_period = float(self.get_parameter("grid_period").value)
        if not self.grid_period > 0:
            raise ParameterError(f"parameter 'grid_period' must be positive, got {self.grid_period}")
        self.belief = Belief(self.grid, self.params.belief, fls_model(self.params), flc_model(self.params))
        self._pending: dict[float, dict] = {}
        self._next_grid_t = 0.0
        self.rejected = 0
        self.updates = 0

        # A fleet (issue 38): every vehicle's sensors, under its namespace, fused into the one belief
        # in the batch runner's order - vehicle 0's FLS, FLC, DLC, then vehicle 1's, ...
        fleet = [str(ns).strip("/") for ns in self.get_parameter("vehicles").value if str(ns).strip("/")]
        self.fleet = fleet
        self.vehicles = len(fleet) or 1
        try:
            self.lost = parse_lost(self.get_parameter("lose").value, self.vehicles)
        except ValueError as exc:
            raise ParameterError(f"parameter 'lose': {exc}") from None
        needs = []
        for v, ns in enumerate(fleet or [None]):
            name = (lambda topic: topic.rel) if ns is None else (lambda topic, ns=ns: topic.under(ns))
            self.create_subscription(ScoutingObservation, name(T.OBS_FLS), lambda m, v=v: self.on_scout(m, v), RELIABLE)
            self.create_subscription(ScoutingObservation, name(T.OBS_FLC), lambda m, v=v: self.on_scout(m, v), RELIABLE)
            self.create_subscription(DlcSample, name(T.DLC), lambda m, v=v: self.on_dlc(m, v), RELIABLE)
            needs += [T.OBS_FLS.name, T.OBS_FLC.name, T.DLC.name] if ns is None else \
                [T.OBS_FLS.under(ns), T.OBS_FLC.under(ns), T.DLC.under(ns)]
        self._setup()
        writers = self._outputs()
        self.graph = GraphMember(self, needs + self._extra_needs(), writers)
        self.fused_t: float | None = None
        self.dropped = 0
        self._first_part_at: dict[float, float] = {}   # stamp -> wall time its first part arrived
        self._lag, self._problems = Recent(), Recent()
        self.last_lag: float | None = None
        self.publish_grids(0.0)
        self.diagnostics = NodeDiagnostics(self, self.health)

    # -- the hooks (class docstring) -----------------------------------------------------------
    def _setup(self) -> None:
        """Called once the map, the parameters and the fleet are known, before the outputs (nothing here)."""

    def _outputs(self) -> dict:
        """Create the publishers; the writers the lockstep handshake counts, by topic name."""
        self.pub_state = self.create_publisher(BeliefState, T.BELIEF_STATE.rel, LATEST)
        self.pub_sub = self.create_publisher(OccupancyGrid, T.BELIEF_SUBSTRATE.rel, LATEST)
        self.pub_coral = self.create_publisher(OccupancyGrid, T.BELIEF_CORAL.rel, LATEST)
        self.pub_entropy = self.create_publisher(OccupancyGrid, T.BELIEF_ENTROPY.rel, LATEST)
        return {T.BELIEF_STATE.name: self.pub_state, T.BELIEF_SUBSTRATE.name: self.pub_sub,
                T.BELIEF_CORAL.name: self.pub_coral, T.BELIEF_ENTROPY.name: self.pub_entropy}

    def _extra_needs(self) -> list[str]:
        """Topics the node needs besides the vehicles' sensors (none)."""
        return []

    def _needed(self, t: float) -> set:
        """The parts the update at ``t`` is complete with: every sensing vehicle's FLS, FLC, DLC."""
        return {(v, s) for v in self.sensing(t) for s in ("fls", "flc", "dlc")}

    def _fuse(self, t: float, parts: dict) -> None:
        """Fuse a complete update into the one belief, vehicle by vehicle (FLS, FLC, DLC: the batch
        runner's order), and publish it."""
        b = self.belief
        for v in self.sensing(t):
            fls, flc, dlc = parts[(v, "fls")], parts[(v, "flc")], parts[(v, "dlc")]
            b.update_fls(fls.cells, fls.outcomes, fls.distances)
            b.update_flc(flc.cells, flc.outcomes, flc.distances)
            b.update_dlc(dlc.cells, dlc.targets)
        b.t = t
        self.pub_state.publish(belief_to_msg(b))

    def _answer_resend(self, t: float) -> None:
        """The update at ``t`` (the last fused) came again: publish its belief again."""
        self.pub_state.publish(belief_to_msg(self.belief))

    def _grid_outputs(self) -> list:
        """(belief, (substrate, coral, entropy publishers)) of every belief drawn as grids."""
        return [(self.belief, (self.pub_sub, self.pub_coral, self.pub_entropy))]

    def health(self) -> Health:
        h = Health(self.get_name())
        h.value("updates", self.updates)
        h.value("t", float(self.fused_t) if self.fused_t is not None else "n/a")
        h.value("last_update_lag_s", self.last_lag if self.last_lag is not None else "n/a")
        h.check("update_lag_s", self._lag.max(), "update lag [s] (max in 10 s)")
        h.value("pending_updates", len(self._pending))
        h.value("rejected", self.rejected)
        h.value("dropped_updates", self.dropped)
        h.check("rejected_recent", self._problems.count(), "rejected or dropped in 10 s")
        return h

    def _reject(self, what: str, exc: Exception) -> None:
        self.rejected += 1
        self._problems.add()
        self.get_logger().warning(f"rejected {what}: {exc}")

    def on_scout(self, msg: ScoutingObservation, vehicle: int = 0) -> None:
        try:
            obs = observation_from_msg(msg, self.grid)
        except MessageError as exc:
            return self._reject("scouting observation", exc)
        if not self._duplicate(obs.t, obs.sensor, vehicle):
            self._first_part_at.setdefault(obs.t, time.monotonic())
            self._pending.setdefault(obs.t, {})[(vehicle, obs.sensor)] = obs
            self._try_fuse(obs.t)

    def on_dlc(self, msg: DlcSample, vehicle: int = 0) -> None:
        try:
            obs = dlc_from_msg(msg, self.grid)
        except MessageError as exc:
            return self._reject("DLC sample", exc)
        if not self._duplicate(obs.t, "dlc", vehicle):
            self._first_part_at.setdefault(obs.t, time.monotonic())
            self._pending.setdefault(obs.t, {})[(vehicle, "dlc")] = obs
            self._try_fuse(obs.t)

    def sensing(self, t: float) -> list[int]:
        """The vehicles whose sensors report at ``t``: all at the start, then those that flew the
        step before (a vehicle lost at T senses at T, then no more: run_fleet's order)."""
        dt = self.params.vehicle.dt
        return [v for v in range(self.vehicles) if t < 1e-9 or t - dt < self.lost.get(v, math.inf) - 1e-9]

    def _duplicate(self, t: float, part: str, vehicle: int = 0) -> bool:
        """A part of an update already fused (a resend): never fused twice; the DLC part, sent
        last (by the last vehicle), answers the resend with the belief of that stamp again."""
        if self.fused_t is None or t > self.fused_t:
            return False
        if t == self.fused_t and part == "dlc" and vehicle == self.sensing(t)[-1]:
            self._answer_resend(t)
            self.graph.answered(t)
        return True

    def _try_fuse(self, t: float) -> None:
        parts = self._pending.get(t, {})
        if not self._needed(t) <= set(parts):
            return
        del self._pending[t]
        for stale in [s for s in self._pending if s < t]:  # an incomplete older update is lost
            self.get_logger().warning(f"dropping incomplete update at t = {stale:.1f} s")
            del self._pending[stale]
            self.dropped += 1
            self._problems.add()
        self._fuse(t, parts)
        self.fused_t = t
        self.updates += 1
        arrived = self._first_part_at.pop(t, None)
        for stale in [s for s in self._first_part_at if s < t]:
            del self._first_part_at[stale]
        if arrived is not None:
            self.last_lag = time.monotonic() - arrived
            self._lag.add(max(self.last_lag, 1e-9))
        self.graph.answered(t)
        if t >= self._next_grid_t:
            self.publish_grids(t)

    def publish_grids(self, t: float) -> None:
        stamp = to_time(t)
        for b, (pub_sub, pub_coral, pub_entropy) in self._grid_outputs():
            p_c = b.target_prob()
            with np.errstate(divide="ignore", invalid="ignore"):
                bits = -(p_c * np.log2(np.where(p_c > 0, p_c, 1)) + (1 - p_c) * np.log2(np.where(p_c < 1, 1 - p_c, 1)))
            pub_sub.publish(occupancy_grid(self.grid, occupancy_values(b.substrate_prob()), stamp))
            pub_coral.publish(occupancy_grid(self.grid, occupancy_values(p_c), stamp))
            pub_entropy.publish(occupancy_grid(self.grid, occupancy_values(bits), stamp))
        self._next_grid_t = t + self.grid_period


def main(args=None) -> int:
    return run_node(BeliefMapperNode, "belief_mapper", args)


if __name__ == "__main__":
    sys.exit(main())
