"""The whole node graph in one process (one rclpy context, one single-threaded executor and
thread per node, as if each were its own process).

Used by the integration tests and by ``himos mission --in-process``; the nodes are the same
classes the entry points start as separate processes.
"""
from __future__ import annotations

import time

import rclpy
from rclpy.parameter import Parameter

from himos_core.ros.common import BackgroundSpin
from himos_planning.nodes.belief_mapper_node import BeliefMapperNode
from himos_planning.nodes.global_planner_node import GlobalPlannerNode
from himos_planning.nodes.local_planner_node import LocalPlannerNode
from himos_sim.mission_graph import fleet_graph, mission_graph
from himos_sim.nodes.channel_node import ChannelNode
from himos_sim.nodes.fleet_sim_node import FleetSimNode
from himos_sim.nodes.sim_node import SimNode


#: The node class of each entry point of the mission graph (mission_graph.py); no recorder here
#: (``extra_nodes`` adds one where a test wants it).
NODE_CLASSES = {"himos_sim_node": SimNode, "belief_mapper": BeliefMapperNode, "global_planner": GlobalPlannerNode,
                "local_planner": LocalPlannerNode, "himos_fleet_sim_node": FleetSimNode, "himos_channel": ChannelNode}


def _params(**values) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


def _start(graph, context):
    return [NODE_CLASSES[spec.executable](context=context, parameter_overrides=_params(**spec.params),
                                          namespace=spec.namespace or None,
                                          cli_args=["--ros-args", *spec.ros_args] if spec.ros_args else None)
            for spec in graph]


def _fly(nodes, sim, timeout: float, what: str, sim_t) -> list[BackgroundSpin]:
    """Spin every node in a thread of its own until the simulator has finished (TimeoutError after
    ``timeout`` s wall); returns the spins, which the caller stops."""
    spins = [BackgroundSpin(n, owns_node=False) for n in nodes]
    deadline = time.monotonic() + timeout
    try:
        while not sim.finished:
            if time.monotonic() > deadline:
                raise TimeoutError(f"{what} did not finish within {timeout:.0f} s wall (sim time {sim_t():.1f} s)")
            time.sleep(0.05)
    except BaseException:
        for spin in spins:
            spin.stop()
        raise
    return spins


def _teardown(context, nodes, spins) -> None:
    for spin in spins:
        spin.stop()
    for n in nodes:
        n.destroy_node()
    rclpy.try_shutdown(context=context)


def run_composed(map_name: str, start, budget: float, seed: int, planner: str = "himos", params_file: str = "",
                 timeout: float = 600.0, extra_nodes=(), sim_params: dict | None = None, mode: str = "lockstep",
                 before_start=None, namespace: str | None = None) -> dict:
    """Fly one mission through the node graph; returns the simulator's timeline and trajectory,
    and each node's ``(use_sim_time, clock now [ns])`` at the end (``clocks``).

    ``sim_params``: further parameters of the simulator node (e.g. ``resend_after``); ``mode``:
    lockstep or realtime, for the simulator and the local planner; ``before_start(nodes)`` is
    called with the nodes by name before they spin (the tests inject faults there).
    """
    context = rclpy.context.Context()
    rclpy.init(context=context)
    nodes = []
    spins: list[BackgroundSpin] = []
    try:
        graph = mission_graph(planner=planner, map_path=map_name, start=start, budget=budget, seed=seed,
                              mode=mode, params_file=params_file, sim_params=sim_params, namespace=namespace)
        nodes += _start(graph, context)
        by_exe = {spec.executable: node for spec, node in zip(graph, nodes)}
        sim, local = by_exe["himos_sim_node"], by_exe["local_planner"]
        for factory in extra_nodes:
            nodes.append(factory(context))
        if before_start is not None:
            before_start({n.get_name(): n for n in nodes})
        spins += _fly(nodes, sim, timeout, "mission", lambda: sim.sim.t)
        time.sleep(1.0)  # deliver the final messages to every subscriber
        clocks = {n.get_name(): (bool(n.get_parameter("use_sim_time").value), n.get_clock().now().nanoseconds)
                  for n in nodes}
        return {"clocks": clocks, "timeline": sim.timeline, "trajectory": sim.trajectory, "sampled": sim.sim.sampled,
                "late": sim.late, "resent": sim.resent, "resends": list(sim.resends),
                "total_targets": sim.world.total_targets, "nodes": {n.get_name(): n for n in nodes},
                "local_planner": local}
    finally:
        _teardown(context, nodes, spins)


def run_composed_fleet(map_name: str, starts, budget: float, seed: int, planner: str = "himos",
                       params_file: str = "", timeout: float = 600.0, lose: dict | None = None,
                       channel: str = "") -> dict:
    """Fly one fleet mission (issue 38) through the fleet's node graph (mission_graph.fleet_graph),
    lockstep (``channel``: over that acoustic link); returns the simulator's team timeline, each
    vehicle's trajectory, the team's count and the least separation."""
    context = rclpy.context.Context()
    rclpy.init(context=context)
    nodes: list = []
    spins: list[BackgroundSpin] = []
    try:
        nodes += _start(fleet_graph(planner=planner, map_path=map_name, starts=starts, budget=budget, seed=seed,
                                   params_file=params_file, lose=lose, channel=channel), context)
        sim = nodes[0]
        spins += _fly(nodes, sim, timeout, "fleet mission", lambda: sim.t)
        time.sleep(0.5)
        return {"timeline": sim.timeline, "trajectories": sim.trajectories, "sampled": sim.sampled,
                "min_separation_m": sim.min_separation, "total_targets": sim.world.total_targets,
                "nodes": {n.get_fully_qualified_name(): n for n in nodes}}
    finally:
        _teardown(context, nodes, spins)
