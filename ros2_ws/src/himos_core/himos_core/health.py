"""Each node's health in figures and a level, for /diagnostics (issue 25).  ROS-free: the nodes
turn a :class:`Health` into a ``diagnostic_msgs/DiagnosticStatus`` (himos_core/ros/diagnostics.py).

A node collects its figures once a second into a :class:`Health`: every figure becomes a key
value, and a figure that crosses one of its node's :data:`LIMITS` raises the level to WARN or
ERROR and adds a phrase to the message.  The limits (docs/vehicle.md, "Diagnostics"):

======================  ===========================  =========  ==========  =====================================
node                    figure                       WARN       ERROR       why
======================  ===========================  =========  ==========  =====================================
local_planner           local solve p95 (last 60)    > 1.0 s    > 2.0 s     half of / the whole N_exec x dt window
local_planner           belief age (wall)            > 2 s      > 5 s       the simulator resends / reports a stall
local_planner           degraded plans (last 10 s)   >= 1       -           IPOPT cut by its real-time deadline
local_planner           late plans (last 10 s)       >= 1       -           a step ran without its own command
local_planner           zero commands (last 10 s)    -          >= 1        no valid plan: the vehicle is stopped
global_planner          last solve time              > 1.0 s    > 5.0 s     the first command of a directive waits
global_planner          rejected requests (10 s)     >= 1       -           a request named no kept belief, ...
belief_mapper           update lag (max, 10 s)       > 0.25 s   > 0.5 s     half a step / a whole 0.5 s step
belief_mapper           rejected or dropped (10 s)   >= 1       -           malformed or incomplete updates
himos_recorder          free disk at the bag         < 1 GiB    < 100 MiB   a 2000 s mission writes ~5 MB
himos_recorder          seconds since a message      > 5 s      -           recording, yet nothing arrives
himos_sim               stopped steps (last 10 s)    -          >= 1        the command timeout stopped the vehicle
himos_sim               late plans (last 10 s)       >= 1       -           a step held the previous command
himos_sim               lockstep stall               reported   -           a node has not answered for 5 s
======================  ===========================  =========  ==========  =====================================

Before the mission starts and after it ends, the figures that need a running mission (belief
age, messages arriving) are reported but not graded.
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field

OK, WARN, ERROR = 0, 1, 2          # diagnostic_msgs/DiagnosticStatus.OK, WARN, ERROR
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}
RECENT_S = 10.0                    # the window of the "last 10 s" counts [s of wall time]


@dataclass(frozen=True)
class Limit:
    """A figure's bounds: WARN above ``warn``, ERROR above ``error`` (None: no such level);
    ``below`` turns both around (free disk space)."""

    warn: float | None
    error: float | None
    below: bool = False


#: The documented limits of every node's figures (module docstring).
LIMITS: dict[str, dict[str, Limit]] = {
    "local_planner": {"solve_p95_s": Limit(1.0, 2.0), "belief_age_s": Limit(2.0, 5.0),
                      "degraded_recent": Limit(0.5, None), "late_recent": Limit(0.5, None),
                      "zero_commands_recent": Limit(None, 0.5)},
    "global_planner": {"last_solve_s": Limit(1.0, 5.0), "rejected_recent": Limit(0.5, None)},
    "belief_mapper": {"update_lag_s": Limit(0.25, 0.5), "rejected_recent": Limit(0.5, None)},
    "himos_recorder": {"free_disk_mib": Limit(1024.0, 100.0, below=True), "idle_s": Limit(5.0, None)},
    "himos_sim": {"stopped_recent": Limit(None, 0.5), "late_recent": Limit(0.5, None)},
}


@dataclass
class Health:
    """One report: a level, the phrases that raised it, and every figure as text."""

    node: str
    level: int = OK
    problems: list[str] = field(default_factory=list)
    values: dict[str, str] = field(default_factory=dict)

    def value(self, key: str, value) -> None:
        """A figure that is reported but not graded."""
        if isinstance(value, float):
            value = "nan" if not math.isfinite(value) else f"{value:.4g}"
        self.values[key] = str(value)

    def check(self, key: str, value: float | None, what: str = "", graded: bool = True) -> None:
        """Report ``value`` and grade it against the node's limit for ``key`` (None: not known yet)."""
        self.value(key, "n/a" if value is None else float(value) if isinstance(value, float) else value)
        limit = LIMITS.get(self.node, {}).get(key)
        if not graded or limit is None or value is None or not math.isfinite(float(value)):
            return
        v = float(value)

        def crossed(bound):
            return bound is not None and (v < bound if limit.below else v > bound)

        label = what or key
        if crossed(limit.error):
            self.raise_to(ERROR, f"{label} {_fmt(v)} {'<' if limit.below else '>'} {_fmt(limit.error)}")
        elif crossed(limit.warn):
            self.raise_to(WARN, f"{label} {_fmt(v)} {'<' if limit.below else '>'} {_fmt(limit.warn)}")

    def raise_to(self, level: int, problem: str) -> None:
        self.level = max(self.level, level)
        self.problems.append(problem)

    @property
    def message(self) -> str:
        return "; ".join(self.problems) if self.problems else "ok"


def _fmt(v: float) -> str:
    return f"{v:g}" if float(v).is_integer() else f"{v:.3g}"


class Recent:
    """Events in the last ``window`` seconds of a clock (wall by default): ``add(n)``, ``count()``."""

    def __init__(self, window: float = RECENT_S, clock=time.monotonic) -> None:
        self.window, self.clock = float(window), clock
        self._events: deque = deque()

    def add(self, n: float = 1.0) -> None:
        if n:
            self._events.append((self.clock(), float(n)))

    def _trim(self) -> None:
        cut = self.clock() - self.window
        while self._events and self._events[0][0] < cut:
            self._events.popleft()

    def count(self) -> float:
        self._trim()
        return sum(n for _, n in self._events)

    def max(self) -> float | None:
        self._trim()
        return max((n for _, n in self._events), default=None)


class Growth:
    """The growth of a running total over the last ``window`` seconds (late plans from a status)."""

    def __init__(self, window: float = RECENT_S, clock=time.monotonic) -> None:
        self._recent = Recent(window, clock)
        self._last: float | None = None

    def update(self, total: float) -> None:
        if self._last is not None and total > self._last:
            self._recent.add(total - self._last)
        self._last = float(total)

    def count(self) -> float:
        return self._recent.count()


def percentile(values, q: float) -> float | None:
    """The ``q``-th percentile (0..100) of ``values``, None if there are none."""
    vals = sorted(float(v) for v in values)
    if not vals:
        return None
    k = (len(vals) - 1) * q / 100.0
    lo, hi = math.floor(k), math.ceil(k)
    return vals[lo] + (vals[hi] - vals[lo]) * (k - lo)
