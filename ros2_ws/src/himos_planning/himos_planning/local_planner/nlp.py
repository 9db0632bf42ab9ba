"""The local planner's NLP (HIMoS Sec. V-E): direct multiple shooting, solved by CasADi + IPOPT.

Structure, as one would write it in rockit::

    variables    X = [x_0 .. x_H]  (3 x H+1),  U = [u_0 .. u_{H-1}]  (3 x H)
    parameters   x_init, v_next, u_prev, e_terminal = e_1..e_H   (by name: LocalNlp.parameters)
    minimise     J_info(x_1..x_H) + J_reg(U, x_H)          J_info = J_scout + J_samp (objective.py)
    subject to   x_0 = x_init
                 x_{k+1} = f(x_k, u_k)                       (the vehicle's kinematics, vehicle.step)
                 v_x,k^2 + v_y,k^2 <= v_max^2,  |omega_k| <= omega_max      (Tab. I)
                 p_k inside the map
                 ||p_k - q_jk||^2 >= d_sep^2   for each other vehicle j    (a fleet only, issue 38)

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
IPOPT instance, and the callbacks.  The constraints' Jacobian and the Hessian of J_reg and the
constraints (about 1 650 MX instructions at H = 20, 4 300 at 60, each a call of CasADi's MX
virtual machine) are expanded into SX functions, which evaluate the same scalar operations in the
same order - CasADi evaluates an MX operation and its SX expansion with the same templated
routines - at a fraction of the cost (issue 23; the outputs are bit-identical, tested).  What changes per cycle: the parameter vector and the belief
snapshot that the callbacks read (:class:`InfoObjective`).  J_info and its exact gradient and
Hessian come from objective.py through CasADi callbacks (callbacks.py: copy-free buffers), and
are handed to IPOPT as the ``grad_f`` and ``hess_lag`` functions; the constraints and J_reg keep
CasADi's own derivatives.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from himos_core.params import Params
from himos_planning.local_planner.callbacks import GradCallback, HessCallback, InfoState, ValueCallback, WorkStop
from himos_planning.local_planner.objective import InfoObjective

def parameter_slices(horizon: int, n_others: int = 0) -> dict[str, slice]:
    """Where each named NLP parameter sits in the parameter vector p (see :meth:`LocalNlp.parameters`);
    ``others``: the other vehicles' predicted positions q_jk, k = 1..H (a fleet's NLP only)."""
    e = slice(8, 8 + horizon)
    out = {"x_init": slice(0, 3), "v_next": slice(3, 5), "u_prev": slice(5, 8), "e_terminal": e}
    if n_others:
        out["others"] = slice(e.stop, e.stop + 2 * horizon * n_others)
    return out


def dynamics(x, u, dt: float):
    """x_{k+1} = f(x_k, u_k): the same Euler step as himos_core.vehicle.step, in CasADi."""
    c, s = ca.cos(x[2]), ca.sin(x[2])
    return ca.vertcat(x[0] + dt * (c * u[0] - s * u[1]), x[1] + dt * (s * u[0] + c * u[1]), x[2] + dt * u[2])


@dataclass
class NlpSolution:
    u: np.ndarray            # (H, 3) controls
    x: np.ndarray            # (H+1, 3) states (rolled out from u)
    status: str              # IPOPT return status
    success: bool
    iterations: int
    solve_time: float
    work: int = 0            # pair evaluations used (see callbacks.InfoState)
    deadline_hit: bool = False  # stopped by the real-time deadline


class LocalNlp:
    """The NLP for one horizon length H, built once (about 0.1 s) and solved every cycle."""

    def __init__(self, horizon: int, params: Params, extent: tuple[float, float, float, float],
                 ipopt_overrides: dict | None = None, expand: bool = True, n_others: int = 0):
        """``expand``: evaluate the constraints' Jacobian and the rest of the Lagrangian's Hessian
        as SX functions expanded from the MX expressions (module docstring); False builds them
        as MX, as before issue 23 (the reference the tests compare with).  ``n_others`` > 0 adds
        the separation constraints from that many other vehicles (a fleet; 0 builds the lone
        vehicle's NLP, unchanged)."""
        self.horizon = H = horizon
        self.params = params
        self.n_others = int(n_others)
        lp, veh = params.local_planner, params.vehicle
        X = ca.MX.sym("X", 3, H + 1)
        U = ca.MX.sym("U", 3, H)
        self.slices = parameter_slices(H, self.n_others)
        self.n_p = (self.slices["others"] if self.n_others else self.slices["e_terminal"]).stop
        p = ca.MX.sym("p", self.n_p)
        # x_init enters through the bounds on x_0 (cheaper than an equality constraint).
        v_next, u_prev, e_term = (p[self.slices[k]] for k in ("v_next", "u_prev", "e_terminal"))
        w = ca.vertcat(ca.vec(X), ca.vec(U))
        self.n_w = w.shape[0]

        g_dyn = [X[:, k + 1] - dynamics(X[:, k], U[:, k], veh.dt) for k in range(H)]
        g_speed = (U[0, :] ** 2 + U[1, :] ** 2).T
        g_sep = []
        if self.n_others:           # ||p_k - q_jk||^2, k = 1..H, vehicle by vehicle
            q = ca.reshape(p[self.slices["others"]], 2, H * self.n_others)
            for j in range(self.n_others):
                qj = q[:, j * H:(j + 1) * H]
                g_sep.append(ca.sum1((X[0:2, 1:] - qj) ** 2).T)
        g = ca.vertcat(*g_dyn, g_speed, *g_sep)
        self.n_sep = H * self.n_others
        self.lbg = np.concatenate([np.zeros(3 * H), np.full(H, -np.inf), np.full(self.n_sep, -np.inf)])
        self.ubg = np.concatenate([np.zeros(3 * H), np.full(H, veh.v_max ** 2), np.full(self.n_sep, np.inf)])

        prev = ca.horzcat(u_prev, U)
        jerk = prev[:, 2:] - 2 * prev[:, 1:-1] + prev[:, :-2] if H >= 2 else ca.MX.zeros(3, 0)
        j_reg = (lp.w_energy * ca.sumsqr(U) + lp.w_jerk * ca.sumsqr(jerk)
                 + lp.w_terminal * ca.dot(e_term, ca.sum1((X[0:2, 1:] - ca.repmat(v_next, 1, H)) ** 2).T))
        self.j_reg = ca.Function("j_reg", [w, p], [j_reg])

        self.info = InfoState(H)
        self._cb_grad = GradCallback(self.info)
        self._cb_hess = HessCallback(self.info)
        self._cb_value = ValueCallback(self.info)
        self._cb_value.deriv = self._cb_grad
        future = ca.vec(X[:, 1:])
        f = self._cb_value(future) + j_reg
        j_info, g_info = self._cb_grad(future)
        h_info = self._cb_hess(future)
        grad_reg = ca.gradient(j_reg, w)
        grad_f = ca.vertcat(ca.MX.zeros(3, 1), g_info, ca.MX.zeros(3 * H, 1)) + grad_reg
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", g.shape[0])
        h_info_full = ca.diagcat(ca.MX(3, 3), h_info, ca.MX(3 * H, 3 * H))
        h_rest = ca.hessian(lam_f * j_reg + ca.dot(lam_g, g), w)[0]
        jac_g = None
        if expand:
            h_rest = ca.Function("h_rest", [w, p, lam_f, lam_g], [h_rest]).expand()(w, p, lam_f, lam_g)
            jac_g = ca.Function("nlp_jac_g", [w, p], [g, ca.jacobian(g, w)], ["x", "p"], ["g", "jac_g_x"]).expand()
        hess = ca.triu(lam_f * h_info_full + h_rest)
        opts = {
            "iteration_callback": self._stop_callback(lp.work_budget if lp.work_budget > 0 else math.inf, g.shape[0]),
            "grad_f": ca.Function("nlp_grad_f", [w, p], [j_info + j_reg, grad_f], ["x", "p"], ["f", "grad_f_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [hess],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
            **({"jac_g": jac_g} if jac_g is not None else {}),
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

    def parameters(self, x_init: np.ndarray, v_next: np.ndarray | None, u_prev: np.ndarray,
                   k_terminal: int, others: np.ndarray | None = None) -> np.ndarray:
        """The parameter vector p by name: the pose the plan starts from, the target v_next
        (None: no terminal cost), the last executed command, the step 1..H at which the
        terminal cost pulls towards v_next, and (a fleet's NLP) the other vehicles' predicted
        positions, ``others`` of shape (n_others, H, 2)."""
        p = np.zeros(self.n_p)
        if self.n_others:
            q = np.asarray(others, dtype=float)
            if q.shape != (self.n_others, self.horizon, 2) or not np.all(np.isfinite(q)):
                raise ValueError(f"others must be {self.n_others} x {self.horizon} x 2 finite positions, got {q.shape}")
            p[self.slices["others"]] = q.reshape(-1)
        p[self.slices["x_init"]] = x_init
        p[self.slices["u_prev"]] = u_prev
        if v_next is not None:
            if not 1 <= k_terminal <= self.horizon:
                raise ValueError(f"k_terminal must be in 1..{self.horizon}, got {k_terminal}")
            p[self.slices["v_next"]] = v_next
            p[self.slices["e_terminal"].start + k_terminal - 1] = 1.0
        return p

    def _stop_callback(self, budget: float, n_g: int) -> WorkStop:
        self._cb_stop = WorkStop(self.info, self.n_w, n_g, self.n_p, budget)   # CasADi keeps no reference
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
              deadline: float = math.inf, sep_lower: np.ndarray | None = None) -> NlpSolution:
        """One IPOPT solve from the guess; ``deadline`` (monotonic s) stops it early, real time only;
        ``sep_lower``: the separation constraints' lower bounds (d_sep^2 each, or less where the
        vehicles are already closer; a fleet's NLP only)."""
        self.info.objective = objective
        self.info.reset()
        self.info.deadline = deadline
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        x_init = p[self.slices["x_init"]]
        lbx[0:3] = ubx[0:3] = x_init
        x_guess = x_guess.copy()
        x_guess[:, :2] = np.clip(x_guess[:, :2], self.lbx[0:2], self.ubx[0:2])
        x_guess[0] = x_init
        t0 = time.perf_counter()
        lbg = self.lbg
        if self.n_sep:
            lbg = lbg.copy()
            lbg[-self.n_sep:] = -np.inf if sep_lower is None else sep_lower
        res = self.solver(x0=self.pack(x_guess, u_guess), p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=self.ubg)
        elapsed = time.perf_counter() - t0
        stats = self.solver.stats()
        status = str(stats.get("return_status", "unknown"))
        x, u = self.unpack(np.asarray(res["x"]))
        return NlpSolution(u=u, x=x, status=status,
                           success=status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"),
                           iterations=int(stats.get("iter_count", 0)), solve_time=elapsed,
                           work=int(self.info.work), deadline_hit=self.info.deadline_hit)
