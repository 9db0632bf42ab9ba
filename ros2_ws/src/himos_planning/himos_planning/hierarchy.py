"""HIMoS: the event-triggered global planner above the 2 Hz receding-horizon local planner (Sec. III).

At every 0.5 s step :meth:`HimosPlanner.control` returns the next command of the current local
plan.  A new local plan is made every N_exec steps (the plan's first N_exec controls are
executed, then the belief is snapshotted again).  The global planner is asked for a new
directive (v_next, T_local) at the start, when the vehicle reaches the region of v_next
(HasReached: it enters the region, which marks it visited), and when the local budget T_local has run out without
reaching it (the node is then marked visited too, so that an unreachable region cannot hold the
vehicle; this case is counted in ``local_timeouts``).  When the global planner reports that no
reward is left anywhere, the local planner continues without a terminal target, purely on
information, and the global planner is asked again every ``EXHAUSTED_RETRY_S``.

The global planner is reached through a *backend* with one call,
``plan(pose, belief, t_remaining, visits) -> Directive``, where ``visits`` is the whole list of
(node id, reach position) the vehicle has reached so far: :class:`InProcessGlobal` in batch mode,
a service client of ``/himos/plan_global`` in the node graph.  Both end in :func:`serve_plan`,
so a batch run and a node-graph run make identical global decisions, and a restarted global
planner node rebuilds its visited set from the next request.

The same class serves the With Prior baseline, with a global planner that follows a fixed route.

``deadline`` (monotonic seconds, or None) is set by the real-time driver (realtime.py)
before each call: a local solve started in that call must be done by then.
"""
from __future__ import annotations

import time
from collections import deque

import numpy as np

from himos_core.planner_api import MissionContext, PlannerTimings, has_reached
from himos_planning.global_planner import GlobalPlanner
from himos_planning.local_planner.planner import LocalPlanner

EXHAUSTED_RETRY_S = 20.0


def serve_plan(global_planner, pose: np.ndarray, belief, t_remaining: float, visits):
    """One global-planner call: merge the reached regions (idempotent), then Alg. 1."""
    for node_id, xy in visits:
        global_planner.mark_visited(int(node_id), np.asarray(xy, dtype=float))
    return global_planner.plan(pose, belief, t_remaining)


class InProcessGlobal:
    """Batch-mode backend: the global planner object itself."""

    def __init__(self, global_planner):
        self.global_planner = global_planner

    def plan(self, pose: np.ndarray, belief, t_remaining: float, visits):
        return serve_plan(self.global_planner, pose, belief, t_remaining, visits)


class HimosPlanner:
    name = "himos"
    needs_ground_truth = False

    def __init__(self, backend_factory=None) -> None:
        """``backend_factory(ctx)`` returns the global backend (default: in-process planner)."""
        self.timings = PlannerTimings()
        self.local_timeouts = 0
        self.directives = []
        self.plans = []
        self.local = None
        self._backend_factory = backend_factory
        self.deadline: float | None = None
        #: a fleet (issue 38): ``others(t, H) -> (n, H, 2)``, the other vehicles' predicted positions
        #: at t + dt .. t + H dt, which the local plan keeps fleet.d_sep from (himos_planning/fleet.py)
        self.others = None
        #: ``separation_margin(t, H) -> (n, H)``: metres added to d_sep where ``others`` is uncertain
        self.separation_margin = None

    def make_global(self, ctx: MissionContext):
        return GlobalPlanner(ctx.grid, ctx.params, seed=ctx.seed)

    def reset(self, ctx: MissionContext) -> None:
        self.ctx = ctx
        self.backend = (self._backend_factory(ctx) if self._backend_factory is not None
                        else InProcessGlobal(self.make_global(ctx)))
        self.visits: list[tuple[int, np.ndarray]] = []
        self.local = LocalPlanner(ctx.grid, ctx.params)
        self.timings = PlannerTimings()
        self.local_timeouts = 0
        self.directive = None
        self.t_directive = 0.0
        self.t_next_global = 0.0
        self._buffer: deque = deque()
        self._u_prev = np.zeros(3)
        self.directives = []
        self.plans = []
        self._endings: list[tuple[str, float]] = []    # (outcome, t) of each ended directive, in order
        self._timeouts: dict[int, int] = {}               # node id -> directives to it that timed out

    # -- global layer ----------------------------------------------------------------------
    def _ask_global(self, t: float, pose: np.ndarray, belief) -> None:
        t0 = time.perf_counter()
        self.directive = self.backend.plan(pose, belief, max(self.ctx.budget - t, 0.0), self.visits)
        self.timings.global_solve_s.append(time.perf_counter() - t0)
        self.t_directive = t
        self.t_next_global = t + EXHAUSTED_RETRY_S if self.directive.exhausted else np.inf
        self.directives.append((t, self.directive))
        self._buffer.clear()

    def _end_directive(self, t: float, outcome: str) -> None:
        """``reached`` (HasReached), ``timeout`` (T_local ran out), ``retry`` (an exhausted
        directive asked again)."""
        self._endings.append((outcome, float(t)))

    def directive_log(self) -> list[dict]:
        """One record per directive (issue 15): issue time, v_next, level, T_local, and how it
        ended; the directive still running when the mission ends is ``open``."""
        out = []
        for k, (t, d) in enumerate(self.directives):
            outcome, t_end = self._endings[k] if k < len(self._endings) else ("open", None)
            out.append({"t": round(float(t), 6), "v_next": [round(float(v), 6) for v in d.v_next],
                        "v_next_id": int(d.v_next_id), "level": str(d.v_next_level),
                        "t_local": round(float(d.t_local), 6), "exhausted": bool(d.exhausted),
                        "outcome": outcome, "t_end": None if t_end is None else round(t_end, 6)})
            if d.t_reach or d.t_dwell:       # t_local_mode 'dynamics' (issue 26): T_local's two parts
                out[-1].update(t_reach=round(float(d.t_reach), 6), t_dwell=round(float(d.t_dwell), 6))
        return out

    def _needs_global(self, t: float, pose: np.ndarray) -> bool:
        d = self.directive
        if d is None:
            return True
        if t >= self.t_next_global:
            self._end_directive(t, "retry")
            return True
        if d.exhausted:
            return False
        if has_reached(pose, d):
            self.visits.append((int(d.v_next_id), np.array(pose[:2], dtype=float)))
            self._end_directive(t, "reached")
            return True
        if t - self.t_directive >= d.t_local:
            self.local_timeouts += 1
            node = int(d.v_next_id)
            self._timeouts[node] = self._timeouts.get(node, 0) + 1
            # Alg. 1 as the paper flies it drops the region; timeout_mode 'keep' (issue 36) keeps it
            # once, its reward scaled by what the DLC has not yet seen there (global_planner/unsampled.py)
            if self.ctx.params.global_planner.timeout_mode != "keep" or self._timeouts[node] >= 2:
                self.visits.append((node, np.array(pose[:2], dtype=float)))
            self._end_directive(t, "timeout")
            return True
        return False

    def local_solve_log(self) -> list[list]:
        """``[t, H, iterations, solve_time, solver_status]`` of every local solve (issue 15)."""
        return [[round(float(t), 6), int(p.horizon), int(p.iterations), round(float(p.solve_time), 6),
                 str(p.solver_status)] for t, p in self.plans]

    # -- local layer -----------------------------------------------------------------------
    def control(self, t: float, pose: np.ndarray, belief) -> np.ndarray:
        if self._needs_global(t, pose):
            self._ask_global(t, pose, belief)
        if not self._buffer:
            d = self.directive
            if d.exhausted:
                # No target: the longest horizon, information only (no terminal cost).
                lp = self.local.params
                v_next, t_local_rem = None, lp.local_planner.h_max * lp.vehicle.dt
            else:
                v_next, t_local_rem = d.v_next, d.t_local - (t - self.t_directive)
            plan = self.local.plan(pose, belief, v_next, t_local_rem, u_prev=self._u_prev, deadline=self.deadline,
                                   others=None if self.others is None else (lambda H, t=t: self.others(t, H)),
                                   margin=None if self.separation_margin is None else
                                   (lambda H, t=t: self.separation_margin(t, H)))
            self.timings.local_solve_s.append(plan.solve_time)
            self.plans.append((t, plan))
            self._buffer.extend(plan.u[: self.local.params.local_planner.n_exec])
        u = self._buffer.popleft()
        self._u_prev = u
        return u


class HimosPlus(HimosPlanner):
    """HIMoS+ (issue 36): HIMoS with the changes the evidence supports, beyond the paper.

    The ``himos_plus`` section of the parameter file says which: the global planner's
    ``reward_mode``, ``gp_prior_mode``, ``t_local_mode`` and ``timeout_mode``, and the local
    planner's horizon (``h_fixed`` > 0: H = h_fixed every cycle, as ``himos_fixed_horizon``).
    ``himos`` itself stays the paper's algorithm.  The global planner runs in-process (in the
    local planner node in a graph), as for the ablations."""

    name = "himos_plus"

    @staticmethod
    def plus_params(params):
        """``params`` with the ``himos_plus`` section applied to the sections it overrides."""
        import dataclasses

        hp = params.himos_plus
        gp = dataclasses.replace(params.global_planner, reward_mode=hp.reward_mode, gp_prior_mode=hp.gp_prior_mode,
                                 t_local_mode=hp.t_local_mode, timeout_mode=hp.timeout_mode)
        lp = params.local_planner
        if hp.h_fixed > 0:
            lp = dataclasses.replace(lp, h_min=hp.h_fixed, h_max=hp.h_fixed)
        return dataclasses.replace(params, global_planner=gp, local_planner=lp)

    def reset(self, ctx: MissionContext) -> None:
        import dataclasses

        super().reset(dataclasses.replace(ctx, params=self.plus_params(ctx.params)))


class HimosAblation(HimosPlanner):
    """HIMoS with local-planner parameters overridden, for the ablations of the report.

    ``himos_no_scout``: w_sub = w_search = 0 (no J_scout); ``himos_no_samp``: w_samp = 0 (no
    J_samp); ``himos_fixed_horizon``: H = h_min every cycle instead of T_local / dt.
    """

    VARIANTS = {
        "himos_no_scout": {"w_sub": 0.0, "w_search": 0.0},
        "himos_no_samp": {"w_samp": 0.0},
        "himos_fixed_horizon": {"h_max": 8, "h_min": 8},
    }

    def __init__(self, variant: str) -> None:
        super().__init__()
        if variant not in self.VARIANTS:
            raise ValueError(f"unknown ablation {variant!r} (known: {', '.join(self.VARIANTS)})")
        self.name = variant
        self._overrides = self.VARIANTS[variant]

    def reset(self, ctx: MissionContext) -> None:
        import dataclasses

        params = dataclasses.replace(ctx.params, local_planner=dataclasses.replace(
            ctx.params.local_planner, **self._overrides))
        super().reset(dataclasses.replace(ctx, params=params))
