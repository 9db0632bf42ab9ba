"""The whole node graph in one process (one rclpy context, one single-threaded executor and
thread per node, as if each were its own process).

Used by the integration tests and by ``himos mission --in-process``; the nodes are the same
classes the entry points start as separate processes.
"""
from __future__ import annotations

import time

import rclpy
from rclpy.parameter import Parameter

from himos_planning.nodes.belief_mapper_node import BeliefMapperNode
from himos_planning.nodes.global_planner_node import GlobalPlannerNode
from himos_planning.nodes.local_planner_node import LocalPlannerNode
from himos_sim.nodes.common import BackgroundSpin
from himos_sim.nodes.sim_node import SimNode


def _params(**values) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


def run_composed(map_name: str, start, budget: float, seed: int, planner: str = "himos", params_file: str = "",
                 timeout: float = 600.0, extra_nodes=(), sim_params: dict | None = None, mode: str = "lockstep",
                 before_start=None) -> dict:
    """Fly one mission through the node graph; returns the simulator's timeline and trajectory.

    ``sim_params``: further parameters of the simulator node (e.g. ``resend_after``); ``mode``:
    lockstep or realtime, for the simulator and the local planner; ``before_start(nodes)`` is
    called with the nodes by name before they spin (the tests inject faults there).
    """
    context = rclpy.context.Context()
    rclpy.init(context=context)
    nodes = []
    spins: list[BackgroundSpin] = []
    try:
        common = dict(map=map_name, params_file=params_file)
        waits = ["belief_mapper", "local_planner"] + (["global_planner"] if planner == "himos" else [])
        sim = SimNode(context=context, parameter_overrides=_params(
            start=[float(v) for v in start], budget=float(budget), seed=int(seed), wait_for_nodes=waits, mode=mode,
            **(sim_params or {}), **common))
        nodes.append(sim)
        nodes.append(BeliefMapperNode(context=context, parameter_overrides=_params(**common)))
        if planner == "himos":
            nodes.append(GlobalPlannerNode(context=context, parameter_overrides=_params(seed=int(seed), **common)))
        local = LocalPlannerNode(context=context, parameter_overrides=_params(
            planner=planner, budget=float(budget), seed=int(seed), mode=mode, **common))
        nodes.append(local)
        for factory in extra_nodes:
            nodes.append(factory(context))
        if before_start is not None:
            before_start({n.get_name(): n for n in nodes})
        spins = [BackgroundSpin(n, owns_node=False) for n in nodes]
        deadline = time.monotonic() + timeout
        while not sim.finished:
            if time.monotonic() > deadline:
                raise TimeoutError(f"mission did not finish within {timeout:.0f} s wall "
                                   f"(sim time {sim.sim.t:.1f} s)")
            time.sleep(0.05)
        time.sleep(1.0)  # deliver the final messages to every subscriber
        return {"timeline": sim.timeline, "trajectory": sim.trajectory, "sampled": sim.sim.sampled,
                "late": sim.late, "resent": sim.resent, "resends": list(sim.resends),
                "total_targets": sim.world.total_targets, "nodes": {n.get_name(): n for n in nodes},
                "local_planner": local}
    finally:
        for spin in spins:
            spin.stop()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)
