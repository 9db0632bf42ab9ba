"""The mission loop shared by every planner, in batch mode and (later) behind the nodes.

One cycle at 2 Hz (HIMoS Sec. II-C, Tab. I)::

    sense (FLS, FLC, DLC at the current pose; DLC sampling scored, Eq. 4)
      -> update the belief (Eq. 3)
      -> ask the planner for the next control u_t
      -> step the vehicle x_{t+1} = f(x_t, u_t, dt)

until the time budget T_total is spent.  The mission starts with a sensor update at t = 0 and
ends with one at t = T_total, so a 2000 s mission has 4000 steps and 4001 updates.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np

from himos_planning.belief import Belief
from himos_sim.params import Params
from himos_sim.sensors import flc_model, fls_model
from himos_sim.simulator import Simulator
from himos_sim.vehicle import wire_pose
from himos_sim.world.grid import GridSpec, SeabedWorld


@dataclass
class PlannerTimings:
    """Wall time of every planner solve [s], for the compute-cost figures."""

    local_solve_s: list[float] = field(default_factory=list)
    global_solve_s: list[float] = field(default_factory=list)


@dataclass(frozen=True)
class MissionContext:
    """What a planner is told at the start of a mission.

    ``truth`` is the ground-truth world and is given only to planners that declare
    ``needs_ground_truth = True`` (the With Prior upper bound); everyone else plans from the belief.
    """

    grid: GridSpec
    params: Params
    start: np.ndarray
    budget: float
    seed: int
    truth: SeabedWorld | None = None


class Planner(Protocol):
    """A planner in the batch runner: the global/local hierarchy and every baseline."""

    name: str
    needs_ground_truth: bool
    timings: PlannerTimings

    def reset(self, ctx: MissionContext) -> None:
        """Prepare for a new mission (called once, before the first control)."""

    def control(self, t: float, pose: np.ndarray, belief: Belief) -> np.ndarray:
        """The body-frame command [v_x, v_y, omega] for the step starting at time ``t``."""


@runtime_checkable
class TakesDeadline(Protocol):
    """A planner whose solves can be cut by a deadline: the real-time driver (runner/realtime.py)
    sets ``deadline`` (monotonic s, or None) before each call of ``control``."""

    deadline: float | None


@runtime_checkable
class HierarchicalPlanner(Planner, Protocol):
    """A planner with a global and a local layer (HIMoS, its ablations, With Prior): what the
    nodes, the real-time driver and the bench read of it besides :class:`Planner`."""

    plans: list                 # (t, LocalPlan) of every local solve, in order
    directives: list            # (t, Directive) of every global directive, in order
    local: Any                  # the LocalPlanner: ``last_snapshot`` (candidates), ``stats``
    deadline: float | None      # set by the real-time driver: a local solve started now ends by then

    def directive_log(self) -> list[dict]:
        """One record per directive: issue time, v_next, level, T_local, outcome."""

    def local_solve_log(self) -> list[list]:
        """``[t, H, iterations, solve_time, solver_status]`` per local solve."""


@dataclass
class MissionResult:
    planner: str
    map: str
    seed: int
    budget_s: float
    start: list[float]
    total_targets: int
    sampled: int
    ratio: float
    timeline: list[list[float]]      # [t_s, sampled] at every sensor update
    trajectory: list[list[float]]    # [t_s, x, y, yaw] at every sensor update
    local_solve_s: list[float]
    global_solve_s: list[float]
    clipped_commands: int
    boundary_hits: int
    wall_s: float
    # HIMoS-type planners only (None otherwise): one record per directive (issue 15: issue time,
    # v_next, level, T_local, outcome reached / timeout / retry / open) and per local solve
    # [t, H, iterations, solve_time, solver_status]
    directives: list[dict] | None = None
    local_solves: list[list] | None = None

    def to_json(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(asdict(self)))

    @classmethod
    def from_json(cls, path: str | Path) -> "MissionResult":
        return cls(**json.loads(Path(path).read_text()))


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
    )
