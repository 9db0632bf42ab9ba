"""The planner API shared by the simulator, the batch runner, the nodes and every planner.

* :class:`Planner`, :class:`HierarchicalPlanner`, :class:`TakesDeadline`: what a planner offers
  the mission loop (HIMoS Sec. II-C: one control per 0.5 s step) and what the nodes and the bench
  read of a global/local hierarchy;
* :class:`MissionContext`: what a planner is told at the start of a mission;
* :class:`Directive`, :class:`PlanStats`: the Global Planner's output (Alg. 1 lines 12-13) with
  named constructors;
* :func:`t_local_of` (Alg. 1 line 13), :func:`reach_radius` and :func:`has_reached` (HasReached,
  Sec. III: the vehicle enters v_next's region): the one implementation of each rule.

Plain dataclasses and protocols; no ROS, no solver.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from himos_core.params import Params
from himos_core.world.grid import GridSpec, SeabedWorld

__all__ = ["PlannerTimings", "MissionContext", "Planner", "TakesDeadline", "HierarchicalPlanner",
           "PlanStats", "Directive", "t_local_of", "reach_radius", "has_reached"]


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
    # Optional, not a protocol member (runtime isinstance checks every member): a class attribute
    # ``uses_budget = False`` declares that no control depends on ``MissionContext.budget``, so a
    # shorter mission is exactly the prefix of a longer one with the same seed (the bench cuts
    # its shorter sweep points from the longest instead of flying each); absent means True.

    def reset(self, ctx: MissionContext) -> None:
        """Prepare for a new mission (called once, before the first control)."""

    def control(self, t: float, pose: np.ndarray, belief: Any) -> np.ndarray:
        """The body-frame command [v_x, v_y, omega] for the step starting at time ``t``."""


@runtime_checkable
class TakesDeadline(Protocol):
    """A planner whose solves can be cut by a deadline: the real-time driver (himos_planning/realtime.py)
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


@dataclass(frozen=True)
class PlanStats:
    """Diagnostics of one plan() call (times in s, lengths in m)."""

    solve_time: float      # the whole call
    gp_time: float         # AggregateNodeStats + TrainGP + posterior + rewards
    op_time: float         # SolveOP
    graph_time: float      # IsBlockObserved / SplitMacroBlock
    n_nodes: int           # |V_opt|
    n_macro: int
    n_micro: int
    n_visited: int         # visited nodes in V_opt
    n_candidates: int      # rewarding nodes within D_rem of the vehicle
    n_split: int           # macro regions split by this call
    d_rem: float           # the OP's budget: D_rem = T_rem / c [m]; t_local_mode 'dynamics': T_rem [s]
    route_reward: float    # sum of r_i over pi*
    route_length: float    # length of pi* from the vehicle position
    iterations: int        # ILS iterations

    @classmethod
    def unsolved(cls, d_rem: float = 0.0, route_reward: float = 0.0, route_length: float = 0.0) -> "PlanStats":
        """The stats of a directive that no solve produced (a fixed route, a stand-in): zeros."""
        return cls(solve_time=0.0, gp_time=0.0, op_time=0.0, graph_time=0.0, n_nodes=0, n_macro=0, n_micro=0,
                   n_visited=0, n_candidates=0, n_split=0, d_rem=float(d_rem), route_reward=float(route_reward),
                   route_length=float(route_length), iterations=0)


@dataclass(frozen=True)
class Directive:
    """Global guidance for the Local Planner: the next target region and its budget T_local."""

    exhausted: bool
    v_next: np.ndarray          # (2,) centroid of the target region, map frame [m]
    v_next_id: int              # stable node id (-1 when exhausted)
    v_next_level: str           # 'macro' | 'micro' ('none' when exhausted)
    v_next_half_size: float     # [m], half the shorter side of the region
    t_local: float              # T_local [s]
    route: np.ndarray           # (K, 2) remaining route after v_next
    route_ids: np.ndarray       # (K,) its node ids
    stats: PlanStats
    over_budget: bool = False   # v_next lies beyond D_rem (nearest rewarding node)
    reach_radius: float = 0.0   # HasReached: half side of v_next's region square [m]
    # t_local_mode 'dynamics' (issue 26): T_local = t_reach + t_dwell (before the T_rem cap) [s];
    # 0 in 'paper' mode.  Diagnostics of the batch runner's directive log, not sent over DDS.
    t_reach: float = 0.0
    t_dwell: float = 0.0

    @classmethod
    def none_left(cls, xy, stats: PlanStats) -> "Directive":
        """No reward left: 'exhausted', v_next = the vehicle position, id -1 (module docstring)."""
        return cls(True, _frozen(np.asarray(xy, dtype=float)[:2]), -1, "none", 0.0, 0.0, _frozen(np.zeros((0, 2))),
                   _frozen(np.zeros(0, dtype=np.int64)), stats, False, 0.0)

    @classmethod
    def to_region(cls, params, v_next, v_next_id: int, level: str, half_size: float, t_local: float,
                  route, route_ids, stats: PlanStats, over_budget: bool = False, t_reach: float = 0.0,
                  t_dwell: float = 0.0) -> "Directive":
        """A directive towards the region of ``v_next``; its HasReached radius from ``params``."""
        return cls(exhausted=False, v_next=_frozen(np.asarray(v_next, dtype=float)), v_next_id=int(v_next_id),
                   v_next_level=level, v_next_half_size=float(half_size), t_local=float(t_local),
                   route=_frozen(np.asarray(route, dtype=float).reshape(-1, 2)),
                   route_ids=_frozen(np.asarray(route_ids, dtype=np.int64)), stats=stats,
                   over_budget=bool(over_budget), reach_radius=reach_radius(params, half_size),
                   t_reach=float(t_reach), t_dwell=float(t_dwell))


def t_local_of(params, e_next: float, t_remaining: float) -> float:
    """T_local = c ||e_next|| (Alg. 1 line 13), at least ``t_local_min`` and at most T_rem
    (module docstring, Edge cases): the paper's rule (``t_local_mode: paper``, and With Prior's in
    both modes); the ``dynamics`` rule is himos_planning/global_planner/time_budget.py."""
    return float(min(max(params.c * float(e_next), params.t_local_min), max(float(t_remaining), 0.0)))


def reach_radius(params, half_size: float) -> float:
    """Half side of the square in which HasReached holds: ``reach_radius_factor`` x the region's
    half size, at least ``reach_min_radius``."""
    return float(max(params.reach_radius_factor * float(half_size), params.reach_min_radius))


def has_reached(pose, directive: Directive) -> bool:
    """HasReached: the position of ``pose`` ([x, y] or [x, y, theta]) lies in v_next's region,
    the square of half side ``directive.reach_radius`` around v_next (module docstring)."""
    if directive.exhausted:
        return False
    xy = np.asarray(pose, dtype=np.float64).ravel()[:2]
    return bool(np.max(np.abs(xy - directive.v_next)) <= directive.reach_radius + 1e-9)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a
