"""The mission loop of a fleet (issue 38): N vehicles, one world, one belief, in batch mode.

One cycle at 2 Hz, as :func:`~himos_sim.runner.mission.run_mission`'s, for every vehicle in a
fixed order (vehicle 0 first)::

    each vehicle senses (FLS, FLC, DLC at its pose; the team's DLC history xi is one mask, so a
      target sampled by one vehicle counts once and is no longer a candidate for the others)
      -> the one belief fuses that vehicle's update (Eq. 3)
    each planner returns its next control from the shared belief (HIMoS-type planners allocate:
      himos_planning/fleet.py)
    every vehicle steps x_{t+1} = f(x_t, u_t, dt)

All sensor noise comes from one generator seeded with the mission seed and drawn vehicle by
vehicle, so a fleet mission is a function of (world, planners, starts, seed).  With one vehicle
the loop is :func:`run_mission`'s, draw for draw (a test checks).

**Modes** (:data:`FLEET_MODES`), for the fleet baselines: ``shared`` (above); ``independent`` -
each vehicle fuses only its own observations into a belief of its own and plans alone (N lone
vehicles, scored as a team: what sharing buys is shared against independent); ``split`` - the
map is cut into N strips side by side (west to east, vehicles by their start's x) and each
vehicle sweeps its own (Boustrophedon only: N lawnmowers on a split map); ``channel`` - each
vehicle fuses its own sensors into a belief of its own and hears the others' evidence summaries
and intents over an acoustic link (``channel=``, a :class:`~himos_sim.channel.ChannelPreset`;
runner/fleet_link.py says what crosses it and what each vehicle plans on).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from itertools import combinations
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from himos_core import numerics
from himos_core.params import Params
from himos_core.planner_api import HierarchicalPlanner, MissionContext, Planner
from himos_core.sensors import flc_model, fls_model
from himos_core.vehicle import wire_pose
from himos_core.world.grid import SeabedWorld
from himos_planning.belief import Belief
from himos_planning.fleet import link_fleet
from himos_sim.simulator import Simulator

__all__ = ["FLEET_MODES", "FleetResult", "run_fleet", "check_starts", "default_starts", "split_areas"]

FLEET_MODES = ("shared", "independent", "split", "channel")


@dataclass
class FleetResult:
    """The record of one fleet mission: the team's count and timeline, each vehicle's record."""

    planner: str
    map: str
    seed: int
    budget_s: float
    vehicles: int
    mode: str                         # FLEET_MODES
    starts: list[list[float]]
    total_targets: int
    sampled: int                      # the team's: each target once
    ratio: float
    timeline: list[list[float]]       # [t_s, team sampled] at every sensor update
    per_vehicle: list[dict]           # trajectory, sampled, solves, directives, clipped, boundary hits
    min_separation_m: float | None    # least distance between two vehicles over the mission (None: one vehicle)
    wall_s: float
    numerics: dict | None = None
    channel: dict | None = None       # the channel mode's link: preset, frames sent, lost, delivered, dropped

    def to_json(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(asdict(self)))


def default_starts(world: SeabedWorld, n: int) -> list[tuple[float, float, float]]:
    """The map's corner start poses (south-west, south-east, north-east, north-west), the first ``n``."""
    from himos_core.world.catalogue import start_poses

    poses = start_poses(world.grid)
    if not 1 <= n <= len(poses):
        raise ValueError(f"{n} vehicles but the map has {len(poses)} corner start poses; give the starts "
                         f"(--starts 'X,Y,YAW;X,Y,YAW;...')")
    return poses[:n]


def check_starts(starts: Sequence[Sequence[float]], world: SeabedWorld, d_sep: float) -> None:
    """One line (ValueError) for start poses outside the map or closer than ``d_sep`` to each other."""
    x0, x1, y0, y1 = world.grid.extent
    for k, s in enumerate(starts):
        if len(s) != 3 or not all(math.isfinite(float(v)) for v in s):
            raise ValueError(f"start {k} must be three finite numbers X,Y,YAW, got {list(s)}")
        if not (x0 <= s[0] <= x1 and y0 <= s[1] <= y1):
            raise ValueError(f"start {k} ({s[0]:g}, {s[1]:g}) is outside the map [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]")
    for (a, sa), (b, sb) in combinations(enumerate(starts), 2):
        d = math.hypot(sa[0] - sb[0], sa[1] - sb[1])
        if d < d_sep:
            raise ValueError(f"starts {a} and {b} are {d:.2f} m apart, closer than fleet.d_sep = {d_sep:g} m")


def split_areas(world: SeabedWorld, starts: Sequence[Sequence[float]]) -> list[tuple[float, float, float, float]]:
    """N strips side by side, west to east, one per vehicle in the order of its start's x."""
    x0, x1, y0, y1 = world.grid.extent
    n = len(starts)
    edges = np.linspace(x0, x1, n + 1)
    order = np.argsort([float(s[0]) for s in starts], kind="stable")
    areas: list = [None] * n
    for strip, k in enumerate(order):
        areas[int(k)] = (float(edges[strip]), float(edges[strip + 1]), float(y0), float(y1))
    return areas


def _vehicle_record(sim: Simulator, planner: Planner, trajectory: list) -> dict:
    hier = isinstance(planner, HierarchicalPlanner)
    return {"planner": planner.name, "sampled": sim.sampled, "trajectory": trajectory,
            "local_solve_s": list(planner.timings.local_solve_s), "global_solve_s": list(planner.timings.global_solve_s),
            "clipped_commands": sim.vehicle.clipped, "boundary_hits": sim.vehicle.boundary_hits,
            "directives": (planner.directive_log() or None) if hier else None,
            "local_solves": planner.local_solve_log() if hier else None}


def run_fleet(world: SeabedWorld, planners: Sequence[Planner], starts: Sequence[Sequence[float]], budget: float,
              seed: int, params: Params, progress: Callable[[float, int], None] | None = None,
              mode: str = "shared", lost: dict[int, float] | None = None, channel=None) -> FleetResult:
    """Fly one fleet mission and score the team (module docstring, Modes; ``lost``: vehicle index ->
    the time it is lost)."""
    lost = dict(lost or {})
    bad = [k for k in lost if not (isinstance(k, int) and 0 <= k < len(planners))]
    if bad:
        raise ValueError(f"cannot lose vehicle {bad[0]}: the fleet has vehicles 0..{len(planners) - 1}")
    if mode not in FLEET_MODES:
        raise ValueError(f"fleet mode must be one of {', '.join(FLEET_MODES)}, got '{mode}'")
    if (mode == "channel") != (channel is not None):
        raise ValueError("fleet mode 'channel' needs a channel (--channel PRESET), and only it takes one")
    if mode == "split":
        if any(p.name != "boustrophedon" for p in planners):
            raise ValueError("fleet mode 'split' sweeps a strip per vehicle: Boustrophedon vehicles only")
        for p, area in zip(planners, split_areas(world, starts)):
            p.area = area
    if not (math.isfinite(budget) and budget > 0):
        raise ValueError(f"budget must be a positive number of seconds, got {budget}")
    if len(planners) != len(starts) or not planners:
        raise ValueError(f"{len(planners)} planners for {len(starts)} start poses")
    if len({id(p) for p in planners}) != len(planners):
        raise ValueError("each vehicle needs a planner of its own")
    if len(planners) > 1:
        check_starts(starts, world, params.fleet.d_sep)
    wall0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    xi = np.zeros(world.grid.size, dtype=bool)
    sims = [Simulator(world, np.asarray(s, dtype=float), params, seed, rng=rng, sampled_mask=xi) for s in starts]
    n_beliefs = len(sims) if mode in ("independent", "channel") else 1
    beliefs = [Belief(world.grid, params.belief, fls_model(params), flc_model(params)) for _ in range(n_beliefs)]
    mine = [beliefs[k if n_beliefs > 1 else 0] for k in range(len(sims))]
    for p, sim in zip(planners, sims):
        p.reset(MissionContext(world.grid, params, sim.pose, float(budget), seed,
                               truth=world if p.needs_ground_truth else None))
    alive = [True] * len(sims)
    if mode == "shared":
        link_fleet(planners, params.fleet.route_discount, poses=lambda: [s.pose for s in sims], dt=params.vehicle.dt,
                   alive=lambda: alive)
    link = None
    if mode == "channel":
        from himos_sim.runner.fleet_link import FleetLink

        link = FleetLink(channel, seed, len(sims), world.grid, params.belief, starts, params.fleet.route_discount,
                         params.vehicle.dt, params.vehicle.v_max, params.local_planner.n_exec)
        link.link(planners)
    dt = params.vehicle.dt
    n_steps = int(math.floor(budget / dt + 1e-9))
    timeline: list[list[float]] = []
    trajectories: list[list[list[float]]] = [[] for _ in sims]
    min_sep = math.inf

    def sense_and_record() -> None:
        nonlocal min_sep
        for j, (sim, traj, belief, up) in enumerate(zip(sims, trajectories, mine, alive)):
            if not up:
                continue
            update = sim.sense()
            belief.update(update)
            if link is not None:
                link.queue_update(j, update, belief)
            p = update.dlc.pose
            traj.append([sim.t, float(p[0]), float(p[1]), float(p[2])])
        timeline.append([sims[0].t, sum(s.sampled for s in sims)])
        for a, b in combinations([s for s, up in zip(sims, alive) if up], 2):
            min_sep = min(min_sep, float(np.hypot(*(a.vehicle.x[:2] - b.vehicle.x[:2]))))

    sense_and_record()
    report_every = max(1, n_steps // 20)
    lost_at = {}
    for k in range(n_steps):
        t = sims[0].t
        for j, t_lost in lost.items():
            if alive[j] and t >= t_lost - 1e-9:
                alive[j] = False
                lost_at[j] = t
                planners[j].directive = None      # out of the others' allocation from now on
        if link is not None:
            link.deliver(t)
        views = mine if link is None else [link.belief(j, b) if up else b for j, (b, up) in enumerate(zip(mine, alive))]
        us = [p.control(t, wire_pose(sim.pose), belief) if up else None
              for p, sim, belief, up in zip(planners, sims, views, alive)]
        if link is not None:
            for j, (p, sim) in enumerate(zip(planners, sims)):
                if alive[j]:
                    link.queue_intent(j, t, getattr(p, "directive", None), sim.pose)
        for sim, u in zip(sims, us):
            if u is not None:
                sim.step(u)
            else:
                sim.t, sim.steps = sim.t + dt, sim.steps + 1     # the clock goes on without it
        sense_and_record()
        if link is not None:
            link.transmit(sims[0].t, [s.pose for s in sims], alive)
        if progress is not None and (k + 1) % report_every == 0:
            progress(sims[0].t, timeline[-1][1])
    total = world.total_targets
    team = timeline[-1][1]
    names = sorted({p.name for p in planners})
    return FleetResult(
        planner="+".join(names), map=world.name, seed=seed, budget_s=float(budget), vehicles=len(sims), mode=mode,
        starts=[[float(v) for v in s] for s in starts], total_targets=total, sampled=int(team),
        ratio=team / total if total else 0.0, timeline=timeline,
        per_vehicle=[{**_vehicle_record(s, p, tr), "lost_at": lost_at.get(j)}
                     for j, (s, p, tr) in enumerate(zip(sims, planners, trajectories))],
        min_separation_m=None if len(sims) == 1 else round(min_sep, 6), wall_s=time.perf_counter() - wall0,
        numerics=numerics.state(), channel=None if link is None else link.stats())
