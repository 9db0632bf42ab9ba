"""CasADi callbacks that hand the numpy objective (objective.py) to IPOPT (HIMoS Sec. V-E).

* :class:`InfoState` - the current cycle's objective, its derivatives memoised by iterate, and
  the count of (step, cell) pair evaluations that the anytime cut is measured in;
* :class:`ValueCallback` - J_info(x_1..x_H), for the line search;
* :class:`GradCallback` - J_info and its gradient, for IPOPT's ``grad_f`` function;
* :class:`HessCallback` - the exact Hessian of J_info, for its ``hess_lag`` function;
* :class:`WorkStop` - IPOPT's iteration callback: stop once the work budget is used.

The three objective callbacks use CasADi's copy-free interface (``eval_buffer``): they read the
iterate from CasADi's input buffer and write J, the gradient and the Hessian straight into its
output buffers (column-major), instead of converting DMs to numpy and back.  That conversion
copied element by element - about 3 ms for the 180 x 180 Hessian at H = 60, on every ``grad_f``
call as well while one callback returned all three - for the same numbers (issue 23).  The
gradient and the Hessian are separate callbacks, so ``grad_f``, which IPOPT calls about twice per
iteration, no longer carries the Hessian; both read the same memoised derivatives.
"""
from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

class InfoState:
    """Holds the current cycle's objective, memoises its derivatives by iterate, counts work.

    ``work`` counts (step, cell) pair evaluations of J_info in the current solve: the cost that
    dominates an iteration (objective.py), and a count that does not depend on the machine.
    """

    def __init__(self, horizon: int):
        self.horizon = horizon
        self.objective: InfoObjective | None = None
        self._key = None
        self._deriv = None
        self.work = 0
        self.deadline = math.inf     # monotonic time at which to stop (real time only, himos_planning/realtime.py)
        self.deadline_hit = False

    def reset(self) -> None:
        """A new solve: a new objective, so no memoised derivatives, and no work used yet."""
        self._key, self._deriv = None, None
        self.work = 0
        self.deadline, self.deadline_hit = math.inf, False

    def value(self, flat: np.ndarray) -> float:
        self.work += self.objective.n_pairs
        return self.objective.value(flat.reshape(self.horizon, 3))

    def derivatives(self, flat: np.ndarray):
        key = flat.tobytes()
        if key != self._key:
            self._key, self._deriv = key, self.objective.derivatives(flat.reshape(self.horizon, 3))
            self.work += self.objective.n_pairs
        return self._deriv


class WorkStop(ca.Callback):
    """IPOPT iteration callback: stop once the solve has used ``budget`` pair evaluations.

    The anytime cut of the local planner (Sec. V: a plan every 0.5 s) expressed as work rather
    than wall time, so that a truncated solve truncates at the same iterate on every machine
    and under any load: the batch runner and the node graph then fly the same mission.
    """

    def __init__(self, info: InfoState, n_x: int, n_g: int, n_p: int, budget: float):
        ca.Callback.__init__(self)
        self.info, self.budget = info, float(budget)
        self._sizes = {"x": n_x, "lam_x": n_x, "g": n_g, "lam_g": n_g, "lam_p": n_p, "f": 1}
        self.construct(f"work_stop_{info.horizon}", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        n = self._sizes.get(ca.nlpsol_out(i), 0)
        return ca.Sparsity.dense(n, 1) if n else ca.Sparsity(0, 0)

    def _stop(self) -> bool:
        if self.info.work >= self.budget:
            return True
        if time.monotonic() >= self.info.deadline:  # real time only: the plan is needed now
            self.info.deadline_hit = True
            return True
        return False

    # The copy-free interface: the decision reads no input, so CasADi need not build six DMs of
    # the iterate for it every iteration (~50 us each time).
    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        stop = self._stop()
        if res[0] is not None:
            _array(res[0])[0] = 1.0 if stop else 0.0
        return 0

    def eval(self, arg):
        return [1 if self._stop() else 0]


def _array(buffer) -> np.ndarray:
    """A float64 view of a CasADi eval_buffer memoryview (no copy)."""
    return np.frombuffer(buffer, dtype=np.float64)


class _IterateCallback(ca.Callback):
    """A callback of the iterate's future poses x_1..x_H (3H values) that reads :class:`InfoState`,
    through CasADi's copy-free interface (module docstring); subclasses give the outputs."""

    _cb_name = ""

    def __init__(self, info: InfoState):
        ca.Callback.__init__(self)
        self.info = info
        self.construct(f"{self._cb_name}_{info.horizon}", {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(3 * self.info.horizon, 1)

    def has_eval_buffer(self):
        return True


class ValueCallback(_IterateCallback):
    """J_info(x_1..x_H) for IPOPT's line search."""

    _cb_name = "j_info"

    def get_n_out(self):
        return 1

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(1, 1)

    def eval_buffer(self, arg, res):
        j = self.info.value(_array(arg[0]))
        if res[0] is not None:             # None: the output is not needed by this call
            _array(res[0])[0] = j
        return 0

    def eval(self, arg):   # CasADi's DM interface (not used by the solver: eval_buffer is)
        return [self.info.value(np.asarray(arg[0]).ravel())]

    # First-order derivative for CasADi's own bookkeeping (IPOPT's final multipliers); the
    # solver's iterations use the grad_f / hess_lag functions built in LocalNlp.
    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        x = ca.MX.sym("x", 3 * self.info.horizon)
        out = ca.MX.sym("out", 1)
        grad = self.deriv(x)[1]
        return ca.Function(name, [x, out], [grad.T], inames, onames, opts)


class GradCallback(_IterateCallback):
    """(J_info, grad J_info) for IPOPT's grad_f function."""

    _cb_name = "j_info_grad"

    def get_n_out(self):
        return 2

    def get_sparsity_out(self, i):
        return [ca.Sparsity.dense(1, 1), ca.Sparsity.dense(3 * self.info.horizon, 1)][i]

    def eval_buffer(self, arg, res):
        j, g, _ = self.info.derivatives(_array(arg[0]))
        if res[0] is not None:             # None: the output is not needed by this call
            _array(res[0])[0] = j
        if res[1] is not None:
            _array(res[1])[:] = g.ravel()
        return 0

    def eval(self, arg):
        j, g, _ = self.info.derivatives(np.asarray(arg[0]).ravel())
        return [j, g.ravel()]


class HessCallback(_IterateCallback):
    """The exact Hessian of J_info (dense 3H x 3H) for IPOPT's hess_lag function."""

    _cb_name = "j_info_hess"

    def get_n_out(self):
        return 1

    def get_sparsity_out(self, i):
        n = 3 * self.info.horizon
        return ca.Sparsity.dense(n, n)

    def eval_buffer(self, arg, res):
        h = self.info.derivatives(_array(arg[0]))[2]
        if res[0] is None:
            return 0
        n = h.shape[0]
        _array(res[0]).reshape(n, n)[:] = h.T    # column-major: the buffer's row c is column c of h
        return 0

    def eval(self, arg):
        return [self.info.derivatives(np.asarray(arg[0]).ravel())[2]]
