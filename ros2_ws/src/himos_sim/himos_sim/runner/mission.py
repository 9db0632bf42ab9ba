"""The mission loop shared by every planner, in batch mode (the nodes run the same cycle over DDS).

One cycle at 2 Hz (HIMoS Sec. II-C, Tab. I)::

    sense (FLS, FLC, DLC at the current pose; DLC sampling scored, Eq. 4)
      -> update the belief (Eq. 3)
      -> ask the planner for the next control u_t
      -> step the vehicle x_{t+1} = f(x_t, u_t, dt)

until the time budget T_total is spent.  The mission starts with a sensor update at t = 0 and
ends with one at t = T_total, so a 2000 s mission has 4000 steps and 4001 updates.
"""
from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np

from himos_core import numerics
from himos_core.params import Params
from himos_core.planner_api import HierarchicalPlanner, MissionContext, Planner
from himos_core.results import MissionResult
from himos_core.sensors import flc_model, fls_model
from himos_core.vehicle import wire_pose
from himos_core.world.grid import SeabedWorld
from himos_planning.belief import Belief
from himos_sim.simulator import Simulator


def run_mission(
    world: SeabedWorld,
    planner: Planner,
    start: np.ndarray,
    budget: float,
    seed: int,
    params: Params,
    progress: Callable[[float, int], None] | None = None,
) -> MissionResult:
    """Fly one mission and score it; deterministic for a given world, planner, start and seed."""
    if not (math.isfinite(budget) and budget > 0):
        raise ValueError(f"budget must be a positive number of seconds, got {budget}")
    wall0 = time.perf_counter()
    start = np.asarray(start, dtype=float)
    sim = Simulator(world, start, params, seed)
    belief = Belief(world.grid, params.belief, fls_model(params), flc_model(params))
    ctx = MissionContext(world.grid, params, sim.pose, float(budget), seed,
                         truth=world if planner.needs_ground_truth else None)
    planner.reset(ctx)

    dt = params.vehicle.dt
    n_steps = int(math.floor(budget / dt + 1e-9))
    timeline: list[list[float]] = []
    trajectory: list[list[float]] = []

    def sense_and_record() -> None:
        update = sim.sense()
        belief.update(update)
        p = update.dlc.pose
        timeline.append([sim.t, sim.sampled])
        trajectory.append([sim.t, float(p[0]), float(p[1]), float(p[2])])

    sense_and_record()
    report_every = max(1, n_steps // 20)
    for k in range(n_steps):
        u = planner.control(sim.t, wire_pose(sim.pose), belief)
        sim.step(u)
        sense_and_record()
        if progress is not None and (k + 1) % report_every == 0:
            progress(sim.t, sim.sampled)

    total = world.total_targets
    return MissionResult(
        planner=planner.name,
        map=world.name,
        seed=seed,
        budget_s=float(budget),
        start=[float(v) for v in start],
        total_targets=total,
        sampled=sim.sampled,
        ratio=sim.sampled / total if total else 0.0,
        timeline=timeline,
        trajectory=trajectory,
        local_solve_s=list(planner.timings.local_solve_s),
        global_solve_s=list(planner.timings.global_solve_s),
        clipped_commands=sim.vehicle.clipped,
        boundary_hits=sim.vehicle.boundary_hits,
        wall_s=time.perf_counter() - wall0,
        directives=(planner.directive_log() or None) if isinstance(planner, HierarchicalPlanner) else None,
        local_solves=planner.local_solve_log() if isinstance(planner, HierarchicalPlanner) else None,
        numerics=numerics.state(),
    )
