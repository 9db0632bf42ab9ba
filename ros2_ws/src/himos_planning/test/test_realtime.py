"""The real-time driver (realtime.py): commands planned ahead are ready before their step,
a planner that honours its deadline degrades instead of arriving late, and one that does not is
detected and restarted from the measured pose.

Time is counted, not slept: a :class:`CountedClock` is the driver's clock and the planners'
"solve time", and it moves only while the driver's worker is blocked (waiting for an update, or
inside a solve), so each test decides the same way on an idle machine and under any load.  A
simulated vehicle steps every DT = 0.25 s of that clock; the planners below stand for HIMoS: a
buffered command on most steps, a long solve every ``n_exec``-th."""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from himos_core.vehicle import step
from himos_planning.realtime import AheadDriver

DT = 0.25
MARGIN = 0.05          # the driver's own margin before a step's start (AheadDriver's ``margin``)


class CountedClock:
    """A clock that only the test moves (:meth:`advance_to`); :meth:`sleep` blocks its caller
    until the clock has passed the wake-up time."""

    def __init__(self) -> None:
        self.t = 0.0
        self._cond = threading.Condition()
        self._wakes: list[float] = []

    def __call__(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        with self._cond:
            wake = self.t + max(0.0, seconds)
            self._wakes.append(wake)
            self._cond.wait_for(lambda: self.t >= wake)
            self._wakes.remove(wake)

    def next_wake(self) -> float | None:
        """The earliest wake-up still in the future (a thread blocked in :meth:`sleep`)."""
        with self._cond:
            future = [w for w in self._wakes if w > self.t]
            return min(future) if future else None

    def advance_to(self, t: float) -> None:
        with self._cond:
            self.t = max(self.t, t)
            self._cond.notify_all()


class WindowPlanner:
    """A solve of ``solve_s`` every ``n_exec`` steps; honours ``deadline`` when ``degrade``."""

    def __init__(self, clock: CountedClock, solve_s: float, degrade: bool, n_exec: int = 4):
        self.clock, self.solve_s, self.degrade, self.n_exec = clock, solve_s, degrade, n_exec
        self.deadline = None
        self.calls: list[tuple[float, np.ndarray]] = []
        self.degraded = 0

    def control(self, t, pose, belief):
        if len(self.calls) % self.n_exec == 0:
            wait = self.solve_s
            if self.degrade and self.deadline is not None and self.clock() + wait > self.deadline - 0.02:
                wait = max(0.0, self.deadline - 0.02 - self.clock())
                self.degraded += 1
            self.clock.sleep(wait)
        self.calls.append((t, np.array(pose)))
        return np.array([0.5, 0.0, 0.1])


def _settle(driver: AheadDriver, clock: CountedClock) -> None:
    """Wait (in real time, however long the machine takes) until the worker is blocked."""
    deadline = time.monotonic() + 60.0
    while not (driver.waiting or clock.next_wake() is not None):
        assert time.monotonic() < deadline, "the worker never blocked"
        assert driver.error is None, driver.error
        time.sleep(0.0005)


def _advance(driver: AheadDriver, clock: CountedClock, t_end: float) -> None:
    """Move the clock to ``t_end`` through every wake-up on the way, each time the worker is blocked."""
    while True:
        _settle(driver, clock)
        wake = clock.next_wake()
        if wake is None or wake > t_end:
            if clock() >= t_end:
                return
            clock.advance_to(t_end)
        else:
            clock.advance_to(wake)


def _fly(make_planner, steps: int, lookahead: int = 4):
    """Step a vehicle every DT of counted time; a step whose command was not sent by the step's
    end holds the last one (late), as the simulator does.  Returns the driver, the late steps,
    the planner and the measured pose of every update."""
    clock = CountedClock()
    planner = make_planner(clock)
    sent: dict[int, tuple[np.ndarray, float]] = {}
    lock = threading.Lock()

    def publish(t, u):
        with lock:
            sent[int(round(t / DT))] = (u, clock())

    driver = AheadDriver(planner, step, DT, lookahead, steps * DT, publish, margin=MARGIN, clock=clock)
    pose, u_last, late, measured = np.array([5.0, 5.0, 0.0]), np.zeros(3), 0, {}
    try:
        driver.update(0.0, pose, belief=None)
        measured[0] = pose.copy()
        while True:                  # the clock starts with the first command, as in sim_node
            _settle(driver, clock)
            if 0 in sent:
                break
            clock.advance_to(clock.next_wake())
        t0 = clock()
        for k in range(steps):
            if k:
                driver.update(k * DT, pose, belief=None)
                measured[k] = pose.copy()
            _advance(driver, clock, t0 + (k + 1) * DT)       # the step runs until its end
            with lock:
                got = sent.pop(k, None)
            if got is None or got[1] > t0 + (k + 1) * DT:
                late += 1
                u = u_last
            else:
                u = got[0]
            pose, u_last = step(pose, u, DT), u
    finally:
        driver.stop(timeout=0)
        clock.advance_to(1e9)        # release a solve in progress
        driver.stop()
    assert driver.error is None
    return driver, late, planner, measured


def test_commands_planned_ahead_are_all_on_time_when_a_solve_fits_the_window():
    # 0.3 s < lookahead x DT = 1.0 s: every command is sent before its step (counted time).
    driver, late, planner, _ = _fly(lambda c: WindowPlanner(c, solve_s=0.3, degrade=False), 24)
    assert late == 0 and driver.stats.behind == 0
    # Each command was planned from the pose the vehicle then had (the prediction is exact here).
    expected = np.array([5.0, 5.0, 0.0])
    for t, p in planner.calls[:20]:
        k = int(round(t / DT))
        assert k == len([c for c in planner.calls if c[0] < t])
        assert np.allclose(p, expected)
        expected = step(expected, np.array([0.5, 0.0, 0.1]), DT)


def test_a_planner_that_honours_its_deadline_degrades_instead_of_arriving_late():
    planner_box = []

    def make(c):
        planner_box.append(WindowPlanner(c, solve_s=3.0, degrade=True))      # far longer than the window
        return planner_box[0]

    driver, late, planner, _ = _fly(make, 20)
    assert planner.degraded >= 3
    assert late == 0 and driver.stats.over_deadline == 0


def test_a_planner_that_ignores_its_deadline_is_late_and_the_driver_restarts_from_the_measured_pose():
    driver, late, planner, measured = _fly(lambda c: WindowPlanner(c, solve_s=2.0, degrade=False), 16)
    assert late > 0 and driver.stats.behind > 0 and driver.stats.over_deadline > 0
    times = [t for t, _ in planner.calls]
    assert times == sorted(times) and len(times) < 16 + 4
    # After each restart the planner was asked for the step that had started, from the pose
    # measured at that step - not from a prediction through commands the vehicle never ran.
    assert driver.stats.restarted_at and len(driver.stats.restarted_at) == driver.stats.behind
    for k in driver.stats.restarted_at:
        first = [p for t, p in planner.calls if int(round(t / DT)) == k][0]
        assert np.array_equal(first, measured[k]), k


def test_lookahead_must_be_positive():
    with pytest.raises(ValueError, match="lookahead"):
        AheadDriver(WindowPlanner(CountedClock(), 0.0, False), step, DT, 0, 10.0, lambda t, u: None)
