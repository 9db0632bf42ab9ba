"""What the local planner node commands when its planner has no valid command (issue 25).  ROS-free.

A *valid* command is what the planner returned for the step: three finite numbers (the vehicle
clips them to its limits, as in a batch run).  The node never sends anything else:

* a planner call that raises or returns something else is answered with **zero velocity** for
  that step (:meth:`CommandGuard.command`), counted in ``zero_commands`` and logged;
* in real time the planner runs ahead in a worker (realtime.py); if it has sent no valid command
  for the last N_exec steps up to the one about to start - it hangs, or fell that far behind -
  the node commands zero velocity for that step (:meth:`CommandGuard.overdue`), counts it and
  says so, until the planner delivers again.  (The simulator's command timeout, 1 s, has stopped
  the vehicle by then; the zero command is the planner's own word, for a vehicle controller that
  has no timeout.)

A lockstep mission whose planner never fails sends exactly the planner's commands, so it stays
equal to the batch run.
"""
from __future__ import annotations

import numpy as np


class CommandGuard:
    """Checks each command and counts the zero commands sent in its place (module docstring)."""

    def __init__(self, n_exec: int) -> None:
        if n_exec < 1:
            raise ValueError(f"n_exec must be at least 1, got {n_exec}")
        self.n_exec = int(n_exec)
        self.zero_commands = 0          # steps commanded zero for want of a valid command
        self.failures = 0               # planner calls that raised or returned an invalid command
        self.last_problem = ""
        self.last_valid_k: int | None = None   # step of the last valid command sent

    def command(self, call, k: int) -> tuple[np.ndarray, str | None]:
        """``call()`` -> the planner's command for step ``k``; (command, None) if valid, else
        (zero, why)."""
        try:
            u = np.asarray(call(), dtype=float)
        except Exception as exc:  # noqa: BLE001 - any planner failure is a missing plan, not a crash
            return self._zero(f"the planner failed: {exc!r}")
        if u.shape != (3,) or not np.all(np.isfinite(u)):
            return self._zero(f"the planner returned an invalid command {u.tolist()!r}")
        self.valid(k)
        return u, None

    def valid(self, k: int) -> None:
        """A valid command for step ``k`` has been sent."""
        self.last_valid_k = k if self.last_valid_k is None else max(self.last_valid_k, k)

    def overdue(self, k: int) -> bool:
        """Real time, at the update of step ``k`` (about to run): no valid command was sent for
        steps k - N_exec + 1 .. k, i.e. none for N_exec steps.  Before the first command: False."""
        return self.last_valid_k is not None and k - self.last_valid_k >= self.n_exec

    def zero_sent(self, why: str) -> None:
        self.zero_commands += 1
        self.last_problem = why

    def _zero(self, why: str) -> tuple[np.ndarray, str]:
        self.failures += 1
        self.zero_sent(why)
        return np.zeros(3), why


class GuardedPlanner:
    """``planner`` whose ``control`` goes through a :class:`CommandGuard` (for the real-time
    worker, which must not die of a planner failure); the rest is the planner's own."""

    def __init__(self, planner, guard: CommandGuard, dt: float, on_zero=None) -> None:
        self._planner, self._guard, self._dt, self._on_zero = planner, guard, float(dt), on_zero

    def control(self, t: float, pose: np.ndarray, belief) -> np.ndarray:
        k = int(round(t / self._dt))
        u, why = self._guard.command(lambda: self._planner.control(t, pose, belief), k)
        if why is not None and self._on_zero is not None:
            self._on_zero(t, why)
        return u

    def __getattr__(self, name):
        return getattr(self._planner, name)

    def __setattr__(self, name, value):
        if name.startswith("_"):
            object.__setattr__(self, name, value)
        else:                                  # e.g. the driver's ``deadline``
            setattr(self._planner, name, value)
