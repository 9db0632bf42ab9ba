"""The local planner's NLP (HIMoS Sec. V-E): direct multiple shooting, solved by CasADi + IPOPT.

Structure, as one would write it in rockit::

    variables    X = [x_0 .. x_H]  (3 x H+1),  U = [u_0 .. u_{H-1}]  (3 x H)
    parameters   x_init, v_next, u_prev, e_1..e_H (the terminal step selector)
    minimise     J_info(x_1..x_H) + J_reg(U, x_H)          J_info = J_scout + J_samp (objective.py)
    subject to   x_0 = x_init
                 x_{k+1} = f(x_k, u_k)                       (the vehicle's kinematics, vehicle.step)
                 v_x,k^2 + v_y,k^2 <= v_max^2,  |omega_k| <= omega_max      (Tab. I)
                 p_k inside the map

J_reg = w_energy sum ||u_k||^2 + w_jerk sum ||u_{k+1} - 2 u_k + u_{k-1}||^2 (u_{-1} = last command)
        + w_terminal sum_k e_k ||p_k - v_next||^2,
the paper's "terminal cost to guide the robot toward the global waypoint v_next" (Sec. V-E): it
always pulls, so the information terms trade a detour against the distance still left to
v_next when T_local runs out.  e is one-hot at k_T = min(H, floor(T_local,remaining / dt)), the
step at which T_local ends (planner.py), or all zero without a v_next.  Usually k_T = H, since
H = floor(T_local,remaining / dt); but below h_min steps of T_local the horizon stays at h_min,
and a pull on p_H would let every replan postpone the arrival past the deadline (in the demo
mission 15 of 90 directives timed out hovering 1-10 cm outside the region that way).  (Before issue 15 it was a hinge that
was zero while v_next could still be reached within T_local; 26 of 70 directives of a 600 s
mission on hard_04 then ran out of T_local short of v_next.)

What is built once per horizon length H and reused every cycle: the symbolic problem, the
IPOPT instance, and the callbacks.  What changes per cycle: the parameter vector and the belief
snapshot that the callbacks read (:class:`InfoObjective`).  J_info and its exact gradient and
Hessian come from numpy (objective.py) through CasADi callbacks, and are handed to IPOPT as the
``grad_f`` and ``hess_lag`` functions; the constraints and J_reg keep CasADi's own derivatives.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from himos_planning.local_planner.objective import InfoObjective
from himos_sim.params import Params

N_FIXED = 8  # x_init (3), v_next (2), u_prev (3); then the terminal selector e_1..e_H


def dynamics(x, u, dt: float):
    """x_{k+1} = f(x_k, u_k): the same Euler step as himos_sim.vehicle.step, in CasADi."""
    c, s = ca.cos(x[2]), ca.sin(x[2])
    return ca.vertcat(x[0] + dt * (c * u[0] - s * u[1]), x[1] + dt * (s * u[0] + c * u[1]), x[2] + dt * u[2])


class _Info:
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
        self.deadline = math.inf     # monotonic time at which to stop (real time only, runner/realtime.py)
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


class _WorkStop(ca.Callback):
    """IPOPT iteration callback: stop once the solve has used ``budget`` pair evaluations.

    The anytime cut of the local planner (Sec. V: a plan every 0.5 s) expressed as work rather
    than wall time, so that a truncated solve truncates at the same iterate on every machine
    and under any load: the batch runner and the node graph then fly the same mission.
    """

    def __init__(self, info: _Info, n_x: int, n_g: int, n_p: int, budget: float):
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

    def eval(self, arg):
        if self.info.work >= self.budget:
            return [1]
        if time.monotonic() >= self.info.deadline:  # real time only: the plan is needed now
            self.info.deadline_hit = True
            return [1]
        return [0]


class _ValueCallback(ca.Callback):
    def __init__(self, info: _Info):
        ca.Callback.__init__(self)
        self.info = info
        self.construct(f"j_info_{info.horizon}", {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(3 * self.info.horizon, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(1, 1)

    def eval(self, arg):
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


class _DerivCallback(ca.Callback):
    def __init__(self, info: _Info):
        ca.Callback.__init__(self)
        self.info = info
        self.construct(f"j_info_derivs_{info.horizon}", {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 3

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(3 * self.info.horizon, 1)

    def get_sparsity_out(self, i):
        n = 3 * self.info.horizon
        return [ca.Sparsity.dense(1, 1), ca.Sparsity.dense(n, 1), ca.Sparsity.dense(n, n)][i]

    def eval(self, arg):
        j, g, h = self.info.derivatives(np.asarray(arg[0]).ravel())
        return [j, g.ravel(), h]


@dataclass
class NlpSolution:
    u: np.ndarray            # (H, 3) controls
    x: np.ndarray            # (H+1, 3) states (rolled out from u)
    status: str              # IPOPT return status
    success: bool
    iterations: int
    solve_time: float
    work: int = 0            # pair evaluations used (see _Info)
    deadline_hit: bool = False  # stopped by the real-time deadline


class LocalNlp:
    """The NLP for one horizon length H, built once (about 0.1 s) and solved every cycle."""

    def __init__(self, horizon: int, params: Params, extent: tuple[float, float, float, float],
                 ipopt_overrides: dict | None = None):
        self.horizon = H = horizon
        self.params = params
        lp, veh = params.local_planner, params.vehicle
        X = ca.MX.sym("X", 3, H + 1)
        U = ca.MX.sym("U", 3, H)
        self.n_p = N_FIXED + H
        p = ca.MX.sym("p", self.n_p)
        # p[0:3] = x_init enters through the bounds on x_0 (cheaper than an equality constraint).
        v_next, u_prev, e_term = p[3:5], p[5:8], p[N_FIXED:N_FIXED + H]
        w = ca.vertcat(ca.vec(X), ca.vec(U))
        self.n_w = w.shape[0]

        g_dyn = [X[:, k + 1] - dynamics(X[:, k], U[:, k], veh.dt) for k in range(H)]
        g_speed = (U[0, :] ** 2 + U[1, :] ** 2).T
        g = ca.vertcat(*g_dyn, g_speed)
        self.lbg = np.concatenate([np.zeros(3 * H), np.full(H, -np.inf)])
        self.ubg = np.concatenate([np.zeros(3 * H), np.full(H, veh.v_max ** 2)])

        prev = ca.horzcat(u_prev, U)
        jerk = prev[:, 2:] - 2 * prev[:, 1:-1] + prev[:, :-2] if H >= 2 else ca.MX.zeros(3, 0)
        j_reg = (lp.w_energy * ca.sumsqr(U) + lp.w_jerk * ca.sumsqr(jerk)
                 + lp.w_terminal * ca.dot(e_term, ca.sum1((X[0:2, 1:] - ca.repmat(v_next, 1, H)) ** 2).T))
        self.j_reg = ca.Function("j_reg", [w, p], [j_reg])

        self.info = _Info(H)
        self._cb_deriv = _DerivCallback(self.info)
        self._cb_value = _ValueCallback(self.info)
        self._cb_value.deriv = self._cb_deriv
        future = ca.vec(X[:, 1:])
        f = self._cb_value(future) + j_reg
        j_info, g_info, h_info = self._cb_deriv(future)
        grad_reg = ca.gradient(j_reg, w)
        grad_f = ca.vertcat(ca.MX.zeros(3, 1), g_info, ca.MX.zeros(3 * H, 1)) + grad_reg
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", g.shape[0])
        h_info_full = ca.diagcat(ca.MX(3, 3), h_info, ca.MX(3 * H, 3 * H))
        h_rest = ca.hessian(lam_f * j_reg + ca.dot(lam_g, g), w)[0]
        hess = ca.triu(lam_f * h_info_full + h_rest)
        opts = {
            "iteration_callback": self._stop_callback(lp.work_budget if lp.work_budget > 0 else math.inf, g.shape[0]),
            "grad_f": ca.Function("nlp_grad_f", [w, p], [j_info + j_reg, grad_f], ["x", "p"], ["f", "grad_f_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [hess],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
            "print_time": False,
            "error_on_fail": False,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "max_iter": lp.max_iter,
                "max_wall_time": lp.max_wall_time,
                "tol": lp.tol,
                "acceptable_tol": 1e-2,
                "acceptable_iter": 5,
                "constr_viol_tol": 1e-8,
                "mu_strategy": "adaptive",
                "linear_solver": "mumps",
                **(ipopt_overrides or {}),
            },
        }
        self.solver = ca.nlpsol(f"local_nlp_{H}", "ipopt", {"x": w, "p": p, "f": f, "g": g}, opts)

        x_min, x_max, y_min, y_max = extent
        margin = 1e-3
        lbx_x = np.tile([x_min + margin, y_min + margin, -np.inf], H + 1)
        ubx_x = np.tile([x_max - margin, y_max - margin, np.inf], H + 1)
        lbx_u = np.tile([-veh.v_max, -veh.v_max, -veh.omega_max], H)
        ubx_u = np.tile([veh.v_max, veh.v_max, veh.omega_max], H)
        self.lbx = np.concatenate([lbx_x, lbx_u])
        self.ubx = np.concatenate([ubx_x, ubx_u])

    def _stop_callback(self, budget: float, n_g: int) -> _WorkStop:
        self._cb_stop = _WorkStop(self.info, self.n_w, n_g, self.n_p, budget)   # CasADi keeps no reference
        return self._cb_stop

    @staticmethod
    def pack(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(x, dtype=float).ravel(), np.asarray(u, dtype=float).ravel()])

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        H = self.horizon
        w = np.asarray(w, dtype=float).ravel()
        return w[: 3 * (H + 1)].reshape(H + 1, 3), w[3 * (H + 1):].reshape(H, 3)

    def total_cost(self, objective: InfoObjective, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> float:
        """J = J_scout + J_samp + J_reg of a plan (x: (H+1, 3), u: (H, 3))."""
        return objective.value(x[1:]) + float(self.j_reg(self.pack(x, u), p))

    def solve(self, objective: InfoObjective, p: np.ndarray, x_guess: np.ndarray, u_guess: np.ndarray,
              deadline: float = math.inf) -> NlpSolution:
        """One IPOPT solve from the guess; ``deadline`` (monotonic s) stops it early, real time only."""
        self.info.objective = objective
        self.info.reset()
        self.info.deadline = deadline
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        lbx[0:3] = ubx[0:3] = p[0:3]
        x_guess = x_guess.copy()
        x_guess[:, :2] = np.clip(x_guess[:, :2], self.lbx[0:2], self.ubx[0:2])
        x_guess[0] = p[0:3]
        t0 = time.perf_counter()
        res = self.solver(x0=self.pack(x_guess, u_guess), p=p, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        elapsed = time.perf_counter() - t0
        stats = self.solver.stats()
        status = str(stats.get("return_status", "unknown"))
        x, u = self.unpack(np.asarray(res["x"]))
        return NlpSolution(u=u, x=x, status=status,
                           success=status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"),
                           iterations=int(stats.get("iter_count", 0)), solve_time=elapsed,
                           work=int(self.info.work), deadline_hit=self.info.deadline_hit)


def rollout(x0: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """States x_0..x_H of controls u (H, 3) from x0, with the vehicle's own step function."""
    from himos_sim.vehicle import step

    xs = [np.asarray(x0, dtype=float)]
    for uk in u:
        xs.append(step(xs[-1], uk, dt))
    return np.asarray(xs)


def clip_plan(u: np.ndarray, v_max: float, omega_max: float) -> np.ndarray:
    """Project every control of a plan onto the admissible set (removes solver round-off)."""
    u = np.array(u, dtype=float)
    speed = np.hypot(u[:, 0], u[:, 1])
    scale = np.where(speed > v_max, v_max / np.maximum(speed, 1e-12), 1.0)
    u[:, :2] *= scale[:, None]
    u[:, 2] = np.clip(u[:, 2], -omega_max, omega_max)
    return u


def _towards(x: np.ndarray, target: np.ndarray, v_max: float, omega_max: float, dt: float) -> np.ndarray:
    """One admissible control moving straight at v_max towards ``target`` (landing on it) while
    the heading turns towards it at most omega_max."""
    from himos_sim.vehicle import wrap

    delta = np.asarray(target, dtype=float) - x[:2]
    dist = math.hypot(delta[0], delta[1])
    if dist < 1e-6:
        return np.zeros(3)
    speed = min(v_max, dist / dt)
    err = wrap(math.atan2(delta[1], delta[0]) - x[2])
    c, s = math.cos(x[2]), math.sin(x[2])
    vx, vy = speed * delta[0] / dist, speed * delta[1] / dist
    return np.array([c * vx + s * vy, -s * vx + c * vy, max(-omega_max, min(omega_max, err / dt))])


def straight_line(x0: np.ndarray, target: np.ndarray | None, horizon: int, v_max: float, omega_max: float,
                  dt: float) -> np.ndarray:
    """Fallback controls: head for ``target`` at v_max (landing on it), turning at <= omega_max.

    Without a target the vehicle keeps its heading at v_max.
    """
    from himos_sim.vehicle import step

    u = np.zeros((horizon, 3))
    x = np.asarray(x0, dtype=float).copy()
    for k in range(horizon):
        u[k] = [v_max, 0.0, 0.0] if target is None else _towards(x, target, v_max, omega_max, dt)
        x = step(x, u[k], dt)
    return u


def candidate_tour(x0: np.ndarray, cand_xy: np.ndarray, target: np.ndarray | None, horizon: int, v_max: float,
                   omega_max: float, dt: float, footprint_half: float) -> np.ndarray | None:
    """Warm-start controls visiting the sampling candidates greedily (nearest first), then ``target``.

    A gradient method only feels a candidate within the DLC proxy's boundary band (~0.5 m), so a
    start that already flies over the nearby candidates lets IPOPT refine a sampling tour rather
    than discover one.  Returns None when no candidate is within reach of the horizon.
    """
    from himos_sim.vehicle import step

    reach = v_max * horizon * dt
    d0 = np.hypot(cand_xy[:, 0] - x0[0], cand_xy[:, 1] - x0[1]) if len(cand_xy) else np.zeros(0)
    left = cand_xy[d0 <= reach]
    if len(left) == 0:
        return None
    u = np.zeros((horizon, 3))
    x = np.asarray(x0, dtype=float).copy()
    for k in range(horizon):
        # Candidates under the footprint now count as visited.
        if len(left):
            near = np.hypot(left[:, 0] - x[0], left[:, 1] - x[1])
            left = left[near > footprint_half * 0.7]
        if len(left):
            near = np.hypot(left[:, 0] - x[0], left[:, 1] - x[1])
            goal = left[int(np.argmin(near))]
        else:
            goal = target
        u[k] = [v_max, 0.0, 0.0] if goal is None else _towards(x, goal, v_max, omega_max, dt)
        x = step(x, u[k], dt)
    return u
