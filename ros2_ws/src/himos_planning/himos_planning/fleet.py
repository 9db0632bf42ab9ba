"""Fleet allocation (issue 38): several HIMoS vehicles over one belief, planned one after another.

Sequential allocation (Singh et al., JAIR 2009): each vehicle's global planner, at its own events
(Alg. 1 per vehicle), solves its OP with the regions the other vehicles have chosen counted as
taken - another vehicle's v_next at reward factor 0 (its visit will gather most of that region),
the rest of its planned route at ``fleet.route_discount`` (it may re-plan before it gets there).
The vehicles share one visited set, as they share one belief: a region one vehicle reached is
visited for all.  :func:`link_fleet` wires planners already reset for their missions; planners
without an in-process global planner (With Prior's route, MCTS, Boustrophedon) fly on their own.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["link_fleet", "predicted_positions", "taken_by_others"]


def taken_by_others(planners: Sequence, k: int, route_discount: float) -> tuple[np.ndarray, np.ndarray]:
    """(node ids, reward factors) of what the vehicles other than ``k`` are heading for now."""
    ids, factors = [], []
    for j, p in enumerate(planners):
        d = getattr(p, "directive", None)
        if j == k or d is None or d.exhausted or d.v_next_id < 0:
            continue
        ids.append(int(d.v_next_id))
        factors.append(0.0)
        rest = np.asarray(d.route_ids, dtype=np.int64)
        ids += rest.tolist()
        factors += [float(route_discount)] * rest.size
    return np.asarray(ids, dtype=np.int64), np.asarray(factors, dtype=np.float64)


def predicted_positions(planner, t: float, horizon: int, dt: float, pose) -> np.ndarray:
    """Where vehicle ``planner`` will be at t + dt .. t + H dt (H x 2): its latest local plan's
    states from where it is in that plan now, then its plan's last position held; without a plan
    (or one that ran out), its current position ``pose``."""
    plans = getattr(planner, "plans", None)
    if not plans:
        return np.repeat(np.asarray(pose, dtype=float)[None, :2], horizon, axis=0)
    t_plan, plan = plans[-1]
    x = np.asarray(plan.x, dtype=float)[:, :2]
    m = int(round((t - float(t_plan)) / dt))
    idx = np.minimum(m + np.arange(1, horizon + 1), x.shape[0] - 1)
    return x[idx]


def link_fleet(planners: Sequence, route_discount: float, poses=None, dt: float | None = None, alive=None) -> int:
    """Give every HIMoS-type planner of the fleet the others' intents and one shared visited set,
    and - with ``poses()`` (every vehicle's current pose) and ``dt`` - the others' predicted
    positions for the separation constraint (``alive()``: which vehicles still fly; a lost one
    leaves it); return how many were linked.  Call after each planner's ``reset``."""
    up = alive if alive is not None else (lambda: [True] * len(planners))
    shared: list = []
    linked = 0
    for k, p in enumerate(planners):
        if poses is not None and hasattr(p, "others"):
            def others(t, H, k=k):
                flying = [j for j, a in enumerate(up()) if a and j != k]
                if not flying:
                    return np.zeros((0, H, 2))
                return np.stack([predicted_positions(planners[j], t, H, dt, poses()[j]) for j in flying])

            p.others = others
        gp = getattr(getattr(p, "backend", None), "global_planner", None)
        if gp is None or not hasattr(gp, "taken"):
            continue
        gp.taken = (lambda k=k: taken_by_others(planners, k, route_discount))
        p.visits = shared
        linked += 1
    return linked
