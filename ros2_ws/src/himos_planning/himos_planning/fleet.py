"""Fleet allocation (issue 38): several HIMoS vehicles over one belief, planned one after another.

Sequential allocation (Singh et al., JAIR 2009): each vehicle's global planner, at its own events
(Alg. 1 per vehicle), solves its OP with the regions the other vehicles have chosen counted as
taken - another vehicle's v_next at reward factor 0 (its visit will gather most of that region),
the rest of its planned route at ``fleet.route_discount`` (it may re-plan before it gets there).
The vehicles share one visited set, as they share one belief: a region one vehicle reached is
visited for all.  :func:`link_fleet` wires planners already reset for their missions; planners
without an in-process global planner (With Prior's route, MCTS, Boustrophedon) fly on their own.

Over an acoustic link (fleet mode ``channel``) a vehicle knows of the others only what it heard:
each one's last :class:`KnownIntent`.  :func:`held_positions`, :func:`separation_margins` and
:func:`taken_heard` turn those into what its planner reads, in batch (himos_sim/runner/fleet_link.py
FleetLink) and in the node graph (:class:`ChannelView`) alike.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

__all__ = ["ChannelView", "Intent", "KnownIntent", "TeamStep", "TeamView", "held_positions", "parse_lost", "link_fleet",
           "predict_from", "predicted_positions", "separation_margins", "taken_by_others", "taken_from", "taken_heard"]

INTENT_PERIOD = 4.0      # s between two intents with an unchanged directive (a position refresh: 2 micromodem frames)
# s: an intent older than two periods means the link is down; a wider disk says nothing more, and the
# planner's other rule (never closer than now) already holds it off
MARGIN_AGE_CAP = 2 * INTENT_PERIOD


def taken_by_others(planners: Sequence, k: int, route_discount: float) -> tuple[np.ndarray, np.ndarray]:
    """(node ids, reward factors) of what the vehicles other than ``k`` are heading for now."""
    return taken_from([getattr(p, "directive", None) for p in planners], k, route_discount)


def taken_from(directives: Sequence, k: int, route_discount: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`taken_by_others` from each vehicle's current directive (None: none, or lost) - in
    batch the planners' own, in the node graph what their intents said (:class:`TeamView`)."""
    ids, factors = [], []
    for j, d in enumerate(directives):
        if j == k or d is None or d.exhausted or d.v_next_id < 0:
            continue
        ids.append(int(d.v_next_id))
        factors.append(0.0)
        rest = np.asarray(d.route_ids, dtype=np.int64)
        ids += rest.tolist()
        factors += [float(route_discount)] * rest.size
    return np.asarray(ids, dtype=np.int64), np.asarray(factors, dtype=np.float64)


@dataclass(frozen=True)
class KnownIntent:
    """Another vehicle's intent as last heard over the link: what :func:`taken_from` reads
    (``exhausted``, ``v_next_id``, ``route_ids``), where it was (``xy``) and when it said so (``sent_t``)."""

    exhausted: bool
    v_next_id: int
    route_ids: np.ndarray
    xy: np.ndarray
    sent_t: float


def held_positions(known: dict, horizon: int) -> np.ndarray:
    """The others' last heard positions, held over the horizon (n x H x 2, by vehicle index):
    over a link a vehicle has no plan of theirs, only where each said it was."""
    rows = [np.repeat(known[j].xy[None, :], horizon, axis=0) for j in sorted(known)]
    return np.stack(rows) if rows else np.zeros((0, horizon, 2))


def separation_margins(known: dict, t: float, horizon: int, v_max: float, dt: float, n_exec: int) -> np.ndarray:
    """Metres added to d_sep around each other vehicle's held position (n x H, the order of
    :func:`held_positions`): where it could have flown at ``v_max`` since its intent was sent (the
    age capped at :data:`MARGIN_AGE_CAP`), until this vehicle's next plan (``n_exec`` steps) - the
    disk its true position is in."""
    steps = np.minimum(np.arange(1, horizon + 1), n_exec) * dt
    rows = [v_max * (min(max(t - known[j].sent_t, 0.0), MARGIN_AGE_CAP) + steps) for j in sorted(known)]
    return np.stack(rows) if rows else np.zeros((0, horizon))


def taken_heard(known: dict, k: int, n: int, route_discount: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`taken_from` of the intents vehicle ``k`` has heard (``known``: vehicle -> KnownIntent)."""
    return taken_from([known.get(j) for j in range(n)], k, route_discount)


def predicted_positions(planner, t: float, horizon: int, dt: float, pose) -> np.ndarray:
    """Where vehicle ``planner`` will be at t + dt .. t + H dt (H x 2): its latest local plan's
    states from where it is in that plan now, then its plan's last position held; without a plan
    (or one that ran out), its current position ``pose``."""
    plans = getattr(planner, "plans", None)
    if not plans:
        return predict_from(None, None, t, horizon, dt, pose)
    t_plan, plan = plans[-1]
    return predict_from(t_plan, np.asarray(plan.x, dtype=float)[:, :2], t, horizon, dt, pose)


def predict_from(t_plan: float | None, plan_xy: np.ndarray | None, t: float, horizon: int, dt: float,
                 pose) -> np.ndarray:
    """:func:`predicted_positions` from a plan made at ``t_plan`` with positions ``plan_xy``
    ((H+1) x 2; None: no plan yet, ``pose`` held)."""
    if plan_xy is None:
        return np.repeat(np.asarray(pose, dtype=float)[None, :2], horizon, axis=0)
    m = int(round((t - float(t_plan)) / dt))
    idx = np.minimum(m + np.arange(1, horizon + 1), plan_xy.shape[0] - 1)
    return plan_xy[idx]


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


def parse_lost(items, n: int | None = None) -> dict[int, float]:
    """``["1@500", ...]`` (VEHICLE@TIME, ``--lose``) as {vehicle: mission time}; one-line ValueError."""
    lost: dict[int, float] = {}
    for item in items or ():
        if not str(item).strip():
            continue
        k, _, t = str(item).partition("@")
        try:
            lost[int(k)] = float(t)
        except ValueError:
            raise ValueError(f"--lose takes VEHICLE@TIME, e.g. 1@500, got '{item}'") from None
        if n is not None and not 0 <= int(k) < n:
            raise ValueError(f"cannot lose vehicle {k}: the fleet has vehicles 0..{n - 1}")
    return lost


@dataclass(frozen=True)
class Intent:
    """What vehicle ``vehicle`` intends after its step at ``t`` (the FleetIntent message, plain):
    its directive (``exhausted``, ``v_next_id``, ``route_ids``; None before the first), its latest
    local plan (``plan_t``, ``plan_xy``; None before the first) and the regions it marked visited
    during that step, in order."""

    vehicle: int
    t: float
    directive: object | None = None
    plan_t: float | None = None
    plan_xy: np.ndarray | None = None
    new_visits: tuple = field(default_factory=tuple)


def intent_of(planner, vehicle: int, t: float, new_visits=()) -> Intent:
    """The intent of one vehicle's planner after its step at ``t`` (a planner without a global
    layer intends nothing the others allocate around, but its plan, if any, still counts)."""
    plans = getattr(planner, "plans", None)
    plan_t, plan_xy = (None, None) if not plans else \
        (float(plans[-1][0]), np.asarray(plans[-1][1].x, dtype=float)[:, :2].copy())
    return Intent(vehicle, float(t), getattr(planner, "directive", None), plan_t, plan_xy, tuple(new_visits))


def _give(planner, service, others, taken, margins=None) -> bool:
    """Wire a node's view into a planner: ``others`` (and ``margins``, where the planner takes
    them), and ``taken`` to its allocating global layer (``service``: the node's client of the
    global planner service, else the planner's in-process one); True if there is one."""
    if hasattr(planner, "others"):
        planner.others = others
        if margins is not None and hasattr(planner, "separation_margin"):
            planner.separation_margin = margins
    gp = service if service is not None else getattr(getattr(planner, "backend", None), "global_planner", None)
    if gp is None or not hasattr(gp, "taken"):
        return False
    gp.taken = taken
    return True


class TeamView:
    """One vehicle's view of the rest of the fleet in the node graph: the others' latest intents
    and poses, arranged so that its planner sees exactly what :func:`link_fleet` gives it in batch.

    In batch, vehicle k plans at step t after vehicles 0..k-1 have planned step t and before
    k+1..N-1 do.  So the view waits for the intents of j < k stamped t and of j > k stamped t - dt
    (:meth:`ready`), and extends the fleet's one visited list in that order (:meth:`catch_up`).

    ``realtime``: a real-time graph waits for nobody - every vehicle plans ahead on its own clock
    (realtime.py), so the view is always ready and gives each other vehicle's newest intent and
    pose, and the visits of every intent heard since the last step, oldest first.  The intents
    arrive on the executor's thread while the planner reads them on its worker's, hence the lock."""

    def __init__(self, k: int, n: int, route_discount: float, dt: float, planner, lost: dict | None = None,
                 realtime: bool = False) -> None:
        self.k, self.n, self.route_discount, self.dt = k, n, float(route_discount), float(dt)
        #: vehicle -> the mission time it is lost (the mission's scenario, as run_fleet's ``lost``): from
        #: then on it plans no step, and it leaves the allocation and the separation constraint
        self.lost = {int(j): float(t) for j, t in (lost or {}).items()}
        self.realtime = bool(realtime)
        self.planner = planner
        self.intents: dict[int, dict[float, Intent]] = {j: {} for j in range(n) if j != k}
        self.poses: dict[int, dict[float, np.ndarray]] = {j: {} for j in range(n) if j != k}
        self.visits: list = []                 # the fleet's one visited list (link_fleet's ``shared``)
        self._merged: dict[int, float] = {}    # j -> stamp of the last intent merged into ``visits``
        self._lock = threading.Lock()

    def flying(self, j: int, t: float) -> bool:
        """Vehicle j plans step ``t`` (run_fleet's ``alive`` at that step)."""
        return t < self.lost.get(j, np.inf) - 1e-9

    def needed(self, t: float) -> dict[int, float]:
        """The stamp of the intent needed from each other vehicle before planning step ``t``: the
        step it planned last before this vehicle's (none from a vehicle that planned no such step).
        Real time: the newest stamp heard from each vehicle still flying."""
        out = {}
        for j in self.intents:
            if self.realtime:
                if self.intents[j] and self.flying(j, t):
                    out[j] = max(self.intents[j])
                continue
            s = t if j < self.k else t - self.dt
            if s > -1e-9 and self.flying(j, s):
                out[j] = s
        return out

    def add_intent(self, intent: Intent) -> None:
        if intent.vehicle in self.intents:
            with self._lock:
                self.intents[intent.vehicle][round(intent.t, 9)] = intent
                self._prune(self.intents[intent.vehicle])

    def add_pose(self, j: int, t: float, pose) -> None:
        if j in self.poses:
            with self._lock:
                self.poses[j][round(t, 9)] = np.asarray(pose, dtype=float)
                self._prune(self.poses[j])

    @staticmethod
    def _prune(by_t: dict, keep: int = 8) -> None:
        for old in sorted(by_t)[:-keep]:
            del by_t[old]

    def ready(self, t: float) -> bool:
        """Every intent and pose the step at ``t`` needs has arrived (real time: always)."""
        if self.realtime:
            return True
        return all(round(s, 9) in self.intents[j] for j, s in self.needed(t).items()) and \
            all(round(t, 9) in p for j, p in self.poses.items() if self.flying(j, t))

    def catch_up(self, t: float) -> None:
        """Extend the fleet's visited list with the others' visits up to this step, in batch order:
        j > k's of step t - dt, then j < k's of step t (real time: every intent not merged yet, by stamp)."""
        with self._lock:
            if self.realtime:
                new = sorted((s, j) for j, by_t in self.intents.items() for s in by_t if s > self._merged.get(j, -1.0))
                for s, j in new:
                    self.visits.extend(self.intents[j][s].new_visits)
                    self._merged[j] = s
                return
            for j, s in sorted(self.needed(t).items(), key=lambda js: (js[1], js[0])):
                key = round(s, 9)
                if self._merged.get(j, -1.0) >= key:
                    continue
                self.visits.extend(self.intents[j][key].new_visits)
                self._merged[j] = key

    def _current(self, j: int, t: float) -> Intent | None:
        s = self.needed(t).get(j)
        return None if s is None else self.intents[j].get(round(s, 9))

    def _pose(self, j: int, t: float) -> np.ndarray:
        by_t = self.poses[j]
        return by_t[max(by_t)] if self.realtime else by_t[round(t, 9)]

    def taken(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        directives = [None] * self.n
        with self._lock:
            for j in self.intents:
                if not self.flying(j, t):
                    continue
                it = self._current(j, t)
                directives[j] = None if it is None else it.directive
        return taken_from(directives, self.k, self.route_discount)

    def others(self, t: float, horizon: int) -> np.ndarray:
        rows = []
        with self._lock:
            for j in sorted(self.intents):
                if not self.flying(j, t) or (self.realtime and not self.poses[j]):
                    continue
                it = self._current(j, t)
                plan_t, plan_xy = (None, None) if it is None else (it.plan_t, it.plan_xy)
                rows.append(predict_from(plan_t, plan_xy, t, horizon, self.dt, self._pose(j, t)))
        return np.stack(rows) if rows else np.zeros((0, horizon, 2))

    def link(self, t_of_step, service=None) -> bool:
        """Give the planner what :func:`link_fleet` gives it in batch - the others' predicted
        positions, and for a planner with an allocating global layer the fleet's visited list and
        the others' intents (``t_of_step()``: the step being planned; ``service``: the local
        planner node's client of the global planner service, whose requests then carry them).
        Call after the planner's ``reset``; True if the planner allocates."""
        if not _give(self.planner, service, self.others, lambda: self.taken(t_of_step())):
            return False
        self.planner.visits = self.visits
        return True


class ChannelView:
    """One vehicle's view of the rest of the fleet over the acoustic link (fleet mode ``channel``)
    in the node graph: what himos_channel says this vehicle heard by each step (the FleetHeard
    message), arranged so that its planner sees exactly what FleetLink.link gives it in batch -
    the others' held positions, the separation margins of their age and the regions their heard
    directives take.  Nothing else of the others reaches it (no intents, no odometry: only the
    link), and its visited set is its own (the planner's).

    In batch every planner of step t reads the link as it stands once the frames due by t are
    merged, and nothing changes it until every vehicle has planned t; so one vehicle's step needs
    only its own heard message of t (:meth:`ready`), whatever the others are doing."""

    def __init__(self, k: int, n: int, route_discount: float, dt: float, v_max: float, n_exec: int, planner) -> None:
        self.k, self.n, self.route_discount, self.dt = k, n, float(route_discount), float(dt)
        self.v_max, self.n_exec = float(v_max), int(n_exec)
        self.planner = planner
        self.heard: dict[float, dict] = {}       # step stamp -> {vehicle: KnownIntent}

    def add_heard(self, t: float, known: dict) -> None:
        self.heard[round(t, 9)] = dict(known)
        TeamView._prune(self.heard)

    def ready(self, t: float) -> bool:
        """What this vehicle heard by step ``t`` has arrived."""
        return round(t, 9) in self.heard

    def known(self, t: float) -> dict:
        return self.heard[round(t, 9)]

    @property
    def visits(self) -> list:
        """The vehicle's own visited list: over a link nobody shares one."""
        return getattr(self.planner, "visits", [])

    def catch_up(self, t: float) -> None:
        """Nothing to take in before step ``t``: the others' visits do not cross the link."""

    def others(self, t: float, horizon: int) -> np.ndarray:
        return held_positions(self.known(t), horizon)

    def margins(self, t: float, horizon: int) -> np.ndarray:
        return separation_margins(self.known(t), t, horizon, self.v_max, self.dt, self.n_exec)

    def taken(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return taken_heard(self.known(t), self.k, self.n, self.route_discount)

    def link(self, t_of_step, service=None) -> bool:
        """Give the planner the link's view as FleetLink.link does in batch (``t_of_step()``: the
        step being planned; ``service``: the local planner node's client of the global planner
        service, whose requests then carry the taken regions).  Call after the planner's
        ``reset``; True if the planner allocates."""
        return _give(self.planner, service, self.others, lambda: self.taken(t_of_step()), self.margins)


class TeamStep:
    """A fleet vehicle's planner as the real-time worker calls it (realtime.py): each step planned
    ahead first takes in the visits the others reported (:meth:`TeamView.catch_up`), then tells them
    its intent (``publish(t, new_visits)``), as the lockstep step does around ``control``;
    ``on_step(t)`` hears which step is being planned.  Everything else is the planner's own."""

    def __init__(self, planner, team: TeamView, publish, on_step=None) -> None:
        object.__setattr__(self, "_p", (planner, team, publish, on_step))

    def control(self, t: float, pose: np.ndarray, belief) -> np.ndarray:
        planner, team, publish, on_step = self._p
        team.catch_up(t)
        if on_step is not None:
            on_step(t)
        n_visits = len(team.visits)
        u = planner.control(t, pose, belief)
        publish(t, team.visits[n_visits:])
        return u

    def __getattr__(self, name):
        return getattr(self._p[0], name)

    def __setattr__(self, name, value):              # e.g. the driver's ``deadline``
        setattr(self._p[0], name, value)
