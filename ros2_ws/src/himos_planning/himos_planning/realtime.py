"""Real-time execution of any planner: each command is planned before the step that needs it.

In real time the vehicle does not wait for the planner: the step that starts at mission time t
is executed with whatever command has arrived by then.  HIMoS computes a new local plan every
N_exec steps, and that solve must not make the first command of the new window late (Sec. VI-D:
"executing N_exec = 4 steps provides a 2.0 s execution horizon, masking computation latency").

:class:`AheadDriver` runs the planner in a worker thread up to ``lookahead`` steps ahead of the
latest update.  For the step at t_next it predicts the pose by rolling the latest measured pose
forward through the commands already sent (the vehicle model of the simulator), and asks the
planner with the latest belief.  Steps whose command is a buffered one return at once, so the
worker runs ahead until it is ``lookahead`` steps in front; a solve then has ``lookahead`` x dt
of wall time before its first command is needed.  The planner is told that moment
(``planner.deadline``, monotonic seconds), and HIMoS's local planner degrades to meet it: IPOPT
stops at the deadline (fewer iterations), or is skipped for the best warm start when no time is
left.  If the worker still falls behind (the step has started without its command: the vehicle
holds the previous one, a *late plan*), it starts again from the measured pose.

The cost of running ahead: a plan is made on a belief up to ``lookahead`` steps older than in
lockstep, where the vehicle waits for each solve.  Lockstep missions do not use this module.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from himos_core.planner_api import TakesDeadline

# Seconds before a step's start by which its command should be sent (delivery and the simulator's
# timer jitter).
DEFAULT_MARGIN = 0.1


@dataclass
class AheadStats:
    commands: int = 0
    over_deadline: int = 0   # commands returned after the moment they were needed
    behind: int = 0          # restarts from the measured pose because the worker fell behind
    restarted_at: list = None  # the steps it restarted at (planned from that step's measured pose)

    def __post_init__(self) -> None:
        if self.restarted_at is None:
            self.restarted_at = []


class AheadDriver:
    """Plans ``lookahead`` steps ahead of the updates in a worker thread (module docstring).

    ``step(pose, u, dt) -> pose`` is the vehicle model; ``publish(t, u)`` sends the command for
    the step at mission time ``t`` (called from the worker thread).
    """

    def __init__(self, planner, step: Callable, dt: float, lookahead: int, t_end: float,
                 publish: Callable[[float, np.ndarray], None], margin: float = DEFAULT_MARGIN,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if lookahead < 1:
            raise ValueError(f"lookahead must be at least 1 step, got {lookahead}")
        self.planner, self.step, self.dt, self.lookahead = planner, step, float(dt), int(lookahead)
        self.t_end, self.publish, self.margin, self.clock = float(t_end), publish, float(margin), clock
        self.stats = AheadStats()
        self.error: BaseException | None = None
        self._cond = threading.Condition()
        self._stopped = False
        self._latest = None        # (t, pose, belief, wall time of arrival)
        self._next_k: int | None = None
        self._sent: dict[int, np.ndarray] = {}
        self._waiting = False
        self._thread = threading.Thread(target=self._run, name="ahead-planner", daemon=True)

    def _k(self, t: float) -> int:
        return int(round(t / self.dt))

    def update(self, t: float, pose: np.ndarray, belief) -> None:
        """A new measured update (pose and belief at mission time ``t``)."""
        with self._cond:
            self._latest = (float(t), np.asarray(pose, dtype=float).copy(), belief, self.clock())
            if self._next_k is None:
                self._next_k = self._k(t)
                self._thread.start()
            self._cond.notify_all()

    def stop(self, timeout: float = 10.0) -> None:
        """No command is published after this call; the worker ends after its current solve
        (waited for up to ``timeout`` s; 0 = do not wait)."""
        with self._cond:
            self._stopped = True
            self._cond.notify_all()
        if timeout > 0 and self._thread.is_alive():
            self._thread.join(timeout)

    @property
    def waiting(self) -> bool:
        """The worker is blocked until the next update: it has planned as far ahead as it may (or
        has ended).  Tests that count time advance their clock only then."""
        with self._cond:
            if not self._thread.is_alive():
                return self._next_k is not None
            return self._waiting and not self._ready()

    def _ready(self) -> bool:
        if self._stopped:
            return True
        t_a = self._latest[0]
        k_a = self._k(t_a)
        return self._next_k < k_a + self.lookahead and self._next_k * self.dt < self.t_end - 1e-9

    def _run(self) -> None:
        try:
            while True:
                with self._cond:
                    self._waiting = True
                    self._cond.wait_for(self._ready)
                    self._waiting = False
                    if self._stopped:
                        return
                    t_a, pose_a, belief, wall_a = self._latest
                    k_a = self._k(t_a)
                    if self._next_k < k_a:        # its step has started already: start again
                        self.stats.behind += 1
                        self.stats.restarted_at.append(k_a)
                        self._next_k = k_a
                    k = self._next_k
                    pose = pose_a
                    for j in range(k_a, k):       # predicted through the commands already sent
                        pose = self.step(pose, self._sent[j], self.dt)
                    for old in [j for j in self._sent if j < k_a]:
                        del self._sent[old]
                needed_at = wall_a + (k - k_a + 1) * self.dt - self.margin
                if isinstance(self.planner, TakesDeadline):
                    self.planner.deadline = needed_at
                u = np.asarray(self.planner.control(k * self.dt, pose, belief), dtype=float)
                if self.clock() > needed_at:
                    self.stats.over_deadline += 1
                with self._cond:
                    if self._stopped:             # stopped during the solve: nothing more is sent
                        return
                    self._sent[k] = u
                    self._next_k = k + 1
                    self.stats.commands += 1
                self.publish(k * self.dt, u)
        except BaseException as exc:  # noqa: BLE001 - reported by the node, never lost in a thread
            self.error = exc

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    @property
    def latest_pose(self) -> np.ndarray | None:
        """The last measured pose (None before the first update)."""
        with self._cond:
            return None if self._latest is None else self._latest[1].copy()


def step_fn():
    """The simulator's vehicle model, for the prediction (one import point)."""
    from himos_core.vehicle import step

    return step

