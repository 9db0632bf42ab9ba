"""The node graph of one mission, described once: which nodes, with which ROS parameters, in
which start order (Sec. III: simulator, belief mapper, global planner service, local planner).

``himos mission`` (launcher.py) starts it as processes, :func:`~himos_sim.nodes.composed.run_composed`
in one process, and ``launch/himos_mission.launch.py`` through an OpaqueFunction, so the three
cannot drift apart.  ROS-free: plain data.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from himos_core.ros import topics as T

#: Planners whose local planner node asks the global planner *service*; the others plan in-process.
GLOBAL_SERVICE_PLANNERS = ("himos",)
SIM_NODE = "himos_sim"          # the simulator's node name (its entry point is himos_sim_node)


@dataclass(frozen=True)
class NodeSpec:
    name: str                   # ROS node name, also what the simulator waits for
    package: str
    executable: str             # console entry point
    params: dict = field(default_factory=dict)
    namespace: str = ""         # ROS namespace of the whole graph ("" = the root)
    remaps: tuple = ()          # (from, to) name remappings

    @property
    def ros_args(self) -> list[str]:
        """The namespace and remappings as ``--ros-args`` items (the parameters apart)."""
        out = ["-r", f"__ns:={self.namespace}"] if self.namespace else []
        for src, dst in self.remaps:
            out += ["-r", f"{src}:={dst}"]
        return out


def graph_namespace(namespace: str | None) -> tuple[str, tuple]:
    """``/auv1`` and its remappings for ``auv1`` (None or "" = the root namespace, none).

    The nodes' own endpoints are relative (topics.py), so the namespace moves them; the sim-time
    subscription every node makes is the absolute /clock, so it is remapped to the graph's own
    ``clock``: two vehicles then share a ROS domain without sharing a clock."""
    ns = (namespace or "").strip("/")
    if not ns:
        return "", ()
    if not all(part and (part[0].isalpha() or part[0] == "_") and all(c.isalnum() or c == "_" for c in part)
               for part in ns.split("/")):
        raise ValueError(f"namespace {namespace!r} is not a valid ROS namespace (letters, digits, _, /)")
    return "/" + ns, (("/clock", "clock"),)


def mission_graph(*, planner: str, map_path: str, start, budget: float, seed: int, mode: str = "lockstep",
                  params_file: str = "", bag: str | None = None, extra_waits=(),
                  sim_params: dict | None = None, namespace: str | None = None,
                  overrides: dict | None = None) -> list[NodeSpec]:
    """The nodes of one mission, in start order: recorder (with ``bag``), simulator, belief
    mapper, global planner (planners in :data:`GLOBAL_SERVICE_PLANNERS`), local planner.

    The simulator starts the mission (t = 0) once every other node, and ``extra_waits`` (e.g. the
    launcher's own follower node), has announced and matched (himos_core/ros/lockstep.py).
    ``namespace`` puts the whole graph under one ROS namespace (:func:`graph_namespace`);
    ``overrides`` (dotted keys of the parameter file, ``{"local_planner.w_terminal": 3.0}``) go to
    every node, so the whole graph flies the same values (each node declares the ones it uses).
    """
    # Sim time in lockstep (the nodes' clocks follow /clock, i.e. mission time); wall time in real time.
    common = {"map": str(map_path), "params_file": str(params_file or ""), "use_sim_time": mode == "lockstep",
              **(overrides or {})}
    nodes: list[NodeSpec] = []
    if bag:
        nodes.append(NodeSpec("himos_recorder", "himos_planning", "himos_recorder",
                              {**common, "bag": str(bag), "planner": planner}))
    service = planner in GLOBAL_SERVICE_PLANNERS
    planners = [NodeSpec("belief_mapper", "himos_planning", "belief_mapper", dict(common))]
    if service:
        planners.append(NodeSpec("global_planner", "himos_planning", "global_planner", {**common, "seed": int(seed)}))
    planners.append(NodeSpec("local_planner", "himos_planning", "local_planner",
                             {**common, "planner": planner, "budget": float(budget), "seed": int(seed),
                              "mode": mode}))
    waits = [n.name for n in planners if n.name != "global_planner"] + list(extra_waits) \
        + (["global_planner"] if service else []) + [n.name for n in nodes]
    sim = NodeSpec(SIM_NODE, "himos_sim", "himos_sim_node",
                   {**common, "start": [float(v) for v in start], "budget": float(budget), "seed": int(seed),
                    "mode": mode, "wait_for_nodes": waits, **(sim_params or {})})
    ns, remaps = graph_namespace(namespace)
    return [dataclasses.replace(n, namespace=ns, remaps=remaps) for n in nodes + [sim] + planners]


#: The topics a fleet's vehicle nodes reach at the fleet's root (topics.FLEET_SHARED): remapped from
#: the relative names they create, so the nodes' code is the same as for one vehicle.
_FLEET_REMAPS = tuple((t.rel, t.name) for t in (T.BELIEF_STATE, T.MISSION_STATUS, T.GRAPH_STATE, T.DIAGNOSTICS,
                                                T.FLEET_INTENT))


def fleet_namespaces(n: int) -> list[str]:
    """``auv0``, ``auv1``, ... : the namespaces of an n-vehicle fleet."""
    return [f"auv{k}" for k in range(n)]


def fleet_graph(*, planner: str, map_path: str, starts, budget: float, seed: int, params_file: str = "",
                bag: str | None = None, extra_waits=(), overrides: dict | None = None,
                lose: dict | None = None, mode: str = "lockstep", channel: str = "") -> list[NodeSpec]:
    """The nodes of a fleet mission (issue 38), in start order: the fleet's simulator and the one
    belief mapper at the root (with ``channel``, himos_channel in its place), then for each vehicle (``/auv0``, ``/auv1``, ...) its global
    planner (planners in :data:`GLOBAL_SERVICE_PLANNERS`) and local planner.  ``mode``: lockstep
    (equals ``himos run --vehicles N``) or realtime (every vehicle on the wall clock, planning ahead;
    TeamView then waits for nobody).

    Vehicle k's nodes plan in the fleet's order (himos_planning/fleet.py TeamView), reach the
    shared topics through remappings (:data:`_FLEET_REMAPS`) and announce themselves as
    ``auvK/<node>`` (himos_core/ros/lockstep.py ``fleet_member``).  ``lose`` ({vehicle: time}, the
    scenario of ``himos run --lose``) goes to the simulator, the belief mapper and every local
    planner, so each knows from when a vehicle plans and senses no more; the launcher kills the lost
    vehicle's nodes then.

    ``channel`` (a preset, ``micromodem:0.3``; lockstep only): the fleet over an acoustic link, the
    graph of ``himos run --fleet-mode channel``.  There is no one belief: himos_channel
    (himos_sim/nodes/channel_node.py) fuses each vehicle's own sensors into its own belief and
    carries the evidence and intents between them, and publishes each vehicle's merged belief, its
    grids and what it heard under its namespace; the vehicles' nodes keep their own belief topic
    (no remapping to the root) and their local planners hear the others only through the link."""
    if channel and mode != "lockstep":
        raise ValueError(f"a fleet over an acoustic link (channel {channel}) flies lockstep only, not {mode}")
    names = fleet_namespaces(len(starts))
    common = {"map": str(map_path), "params_file": str(params_file or ""), "use_sim_time": mode == "lockstep",
              **(overrides or {})}
    if lose:
        common["lose"] = [f"{int(k)}@{float(t)!r}" for k, t in sorted(lose.items())]
    service = planner in GLOBAL_SERVICE_PLANNERS
    flat_starts = [float(v) for s in starts for v in s]
    if channel:
        mapper = NodeSpec("himos_channel", "himos_sim", "himos_channel",
                          {**common, "vehicles": names, "starts": flat_starts, "seed": int(seed),
                           "channel": str(channel)})
        remaps = tuple(r for r in _FLEET_REMAPS if r[0] != T.BELIEF_STATE.rel)   # each vehicle's belief is its own
    else:
        mapper = NodeSpec("belief_mapper", "himos_planning", "belief_mapper", {**common, "vehicles": names})
        remaps = _FLEET_REMAPS
    vehicles: list[NodeSpec] = []
    waits = [mapper.name, *extra_waits]
    recorder = []
    if bag:
        recorder = [NodeSpec("himos_recorder", "himos_planning", "himos_recorder",
                             {**common, "bag": str(bag), "planner": planner, "vehicles": names,
                              **({"own_beliefs": True} if channel else {})})]
    for k, ns in enumerate(names):
        if service:
            vehicles.append(NodeSpec("global_planner", "himos_planning", "global_planner",
                                     {**common, "seed": int(seed), "vehicle_index": k},
                                     namespace="/" + ns, remaps=remaps))
            waits.append(f"{ns}/global_planner")
        vehicles.append(NodeSpec("local_planner", "himos_planning", "local_planner",
                                 {**common, "planner": planner, "budget": float(budget), "seed": int(seed),
                                  "mode": mode, "vehicles": names, "vehicle_index": k,
                                  **({"channel": str(channel)} if channel else {})},
                                 namespace="/" + ns, remaps=remaps))
        waits.append(f"{ns}/local_planner")
    sim = NodeSpec(SIM_NODE, "himos_sim", "himos_fleet_sim_node",
                   {**common, "vehicles": names, "starts": flat_starts,
                    "budget": float(budget), "seed": int(seed), "mode": mode,
                    "wait_for_nodes": waits + [n.name for n in recorder]})
    return [*recorder, sim, mapper, *vehicles]
