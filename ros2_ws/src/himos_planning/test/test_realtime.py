"""The real-time driver (realtime.py): commands planned ahead are ready before their step,
a planner that honours its deadline degrades instead of arriving late, and one that does not is
detected and restarted from the measured pose.

A simulated vehicle ticks in real time with a short step (dt = 0.25 s); the planners below stand
for HIMoS: a buffered command on most steps, a long solve every ``n_exec``-th."""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from himos_core.vehicle import step
from himos_planning.realtime import AheadDriver

DT = 0.25


class WindowPlanner:
    """A solve of ``solve_s`` every ``n_exec`` steps; honours ``deadline`` when ``degrade``."""

    def __init__(self, solve_s: float, degrade: bool, n_exec: int = 4):
        self.solve_s, self.degrade, self.n_exec = solve_s, degrade, n_exec
        self.deadline = None
        self.calls: list[tuple[float, np.ndarray]] = []
        self.degraded = 0

    def control(self, t, pose, belief):
        if len(self.calls) % self.n_exec == 0:
            wait = self.solve_s
            if self.degrade and self.deadline is not None and time.monotonic() + wait > self.deadline - 0.02:
                wait = max(0.0, self.deadline - 0.02 - time.monotonic())
                self.degraded += 1
            time.sleep(wait)
        self.calls.append((t, np.array(pose)))
        return np.array([0.5, 0.0, 0.1])


def _fly(planner, steps: int, lookahead: int = 4):
    """Tick a vehicle every DT of wall time; a step without its command holds the last one (late)."""
    sent: dict[int, np.ndarray] = {}
    lock = threading.Lock()

    def publish(t, u):
        with lock:
            sent[int(round(t / DT))] = u

    driver = AheadDriver(planner, step, DT, lookahead, steps * DT, publish, margin=0.05)
    pose, u_last, late = np.array([5.0, 5.0, 0.0]), np.zeros(3), 0
    try:
        driver.update(0.0, pose, belief=None)
        while 0 not in sent:        # the clock starts with the first command, as in sim_node
            time.sleep(0.005)
        t0 = time.monotonic()
        for k in range(steps):
            if k:
                driver.update(k * DT, pose, belief=None)
            time.sleep(max(0.0, t0 + (k + 1) * DT - time.monotonic()))   # the step runs until its end
            with lock:
                u = sent.pop(k, None)
            if u is None:
                late += 1
                u = u_last
            pose, u_last = step(pose, u, DT), u
    finally:
        driver.stop()
    assert driver.error is None
    return driver, late, pose


def test_commands_planned_ahead_are_all_on_time_when_a_solve_fits_the_window():
    planner = WindowPlanner(solve_s=0.3, degrade=False)     # < lookahead x DT = 1.0 s
    driver, late, pose = _fly(planner, 24)
    assert late == 0 and driver.stats.behind == 0
    # Each command was planned from the pose the vehicle then had (the prediction is exact here).
    expected = np.array([5.0, 5.0, 0.0])
    for t, p in planner.calls[:20]:
        k = int(round(t / DT))
        assert k == len([c for c in planner.calls if c[0] < t])
        assert np.allclose(p, expected)
        expected = step(expected, np.array([0.5, 0.0, 0.1]), DT)


def test_a_planner_that_honours_its_deadline_degrades_instead_of_arriving_late():
    planner = WindowPlanner(solve_s=3.0, degrade=True)      # far longer than the window
    driver, late, _ = _fly(planner, 20)
    assert planner.degraded >= 3
    assert late == 0 and driver.stats.over_deadline == 0


def test_a_planner_that_ignores_its_deadline_is_late_and_the_driver_restarts_from_the_measured_pose():
    planner = WindowPlanner(solve_s=2.0, degrade=False)
    driver, late, _ = _fly(planner, 16)
    assert late > 0 and driver.stats.behind > 0
    # After a restart the planner was asked for the current step again, from the measured pose.
    times = [t for t, _ in planner.calls]
    assert times == sorted(times) and len(times) < 16 + 4


def test_lookahead_must_be_positive():
    with pytest.raises(ValueError, match="lookahead"):
        AheadDriver(WindowPlanner(0.0, False), step, DT, 0, 10.0, lambda t, u: None)
