"""The local planner node's command guard (safety.py): only valid commands go out; a failed
planner call, and in real time N_exec steps without a valid command, become zero velocity."""
from __future__ import annotations

import numpy as np
import pytest

from himos_planning.safety import CommandGuard, GuardedPlanner


def test_a_valid_command_passes_unchanged_and_a_failure_becomes_zero():
    g = CommandGuard(n_exec=4)
    u = np.array([0.3, -0.1, 0.2])
    out, why = g.command(lambda: u, k=0)
    assert why is None and np.array_equal(out, u)           # the planner's numbers, exactly
    out, why = g.command(lambda: 1 / 0, k=1)
    assert np.array_equal(out, np.zeros(3)) and "ZeroDivisionError" in why
    out, why = g.command(lambda: [0.1, float("nan"), 0.0], k=2)
    assert np.array_equal(out, np.zeros(3)) and "invalid command" in why
    out, why = g.command(lambda: [0.1, 0.2], k=3)
    assert why is not None
    assert (g.zero_commands, g.failures, g.last_valid_k) == (3, 3, 0)


def test_no_valid_command_for_n_exec_steps_is_overdue():
    g = CommandGuard(n_exec=4)
    assert not g.overdue(10)                  # nothing sent yet: the mission has not started
    g.valid(6)
    assert not g.overdue(9) and g.overdue(10) and g.overdue(12)
    g.valid(11)
    assert not g.overdue(12)
    with pytest.raises(ValueError):
        CommandGuard(0)


def test_the_guarded_planner_forwards_the_deadline_and_counts_zero_commands():
    class P:
        deadline = None

        def control(self, t, pose, belief):
            if t >= 1.0:
                raise RuntimeError("solver crashed")
            return np.array([0.5, 0.0, 0.0])

    inner, g, zeros = P(), CommandGuard(4), []
    planner = GuardedPlanner(inner, g, dt=0.5, on_zero=lambda t, why: zeros.append((t, why)))
    planner.deadline = 12.5
    assert inner.deadline == 12.5 and planner.deadline == 12.5
    assert planner.control(0.5, None, None)[0] == 0.5
    assert np.array_equal(planner.control(1.0, None, None), np.zeros(3))
    assert zeros == [(1.0, "the planner failed: RuntimeError('solver crashed')")] and g.last_valid_k == 1
