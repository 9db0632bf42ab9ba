"""The dynamics-aware local time budget, ``global_planner.t_local_mode: dynamics`` (issue 26).

The paper converts time to distance and back with one factor, D_rem = T_rem / c and
T_local = c ||e_next|| (Alg. 1 lines 10 and 13, Tab. I: c = 6), and names a dynamics-aware
allocation as future work (Sec. VII).  This mode prices a second with the vehicle model instead,
in both levels:

**T_local** of a directive towards region v (square of half side rho = HasReached's):

    T_local = dt ceil(T_reach / dt) + dt floor(T_dwell / dt),  capped at T_rem

* ``T_reach``: :func:`himos_core.vehicle.reach_time_lower_bound` from the current pose and
  heading - forward flight under Tab. I's v_max and omega_max, no free factor.  Rounded up to
  whole steps: the vehicle is only seen inside the region at the end of a step (HasReached is
  checked every dt), so dt ceil(T_reach / dt) is still a lower bound.
* ``T_dwell``: what the region's expected unsampled targets take the DLC,

      N_v      = sum_{j in R_v, xi_j = 0} B^C_j P_v,j(s = 1)
      T_dwell  = min(N_v L_DLC / v_max,  A_v,unsampled / (L_DLC v_max))

  with B^C_j = sigma(l^C_j) = P(c_j = 1 | s_j = 1, z), the FLC's coral belief (Sec. II-B), over
  the cells the DLC has not yet looked at (xi, Eq. 4).  P(s = 1) is the substrate belief where the
  region is observed and the substrate GP where it is not, the split Alg. 1 itself makes: a micro
  region (IsBlockObserved held) takes its cells' own B^S_j, so N_v is the belief's expected count
  sum P(c_j = 1 | z) (the GP is trained on these regions' means, and its 4 m kernel smooths a
  confirmed-sand region next to a reef up to mu ~ 0.17, i.e. ~5 phantom targets); a macro region
  (not yet observed) takes the GP's prediction mu_v clipped to [0, 1] (Sec. IV-B; zero prior mean,
  so an unexplored region far from any evidence expects none).  A sparse target costs one footprint length
  of flight at the sampling speed (L_DLC / v_max = 2 s in Tab. I); a dense patch never costs more
  than one sweep of the region's unsampled area at the DLC's swath rate L_DLC v_max (0.5 m^2/s).
  Counted in whole steps, rounded down, as the local planner counts its horizon (H = floor(T/dt),
  Sec. V-E): a region whose expected targets need less than a step - e.g. confirmed sand, where
  saturated log-odds leave ~1e-3 - gets none.

**D_rem**: the OP's budget is T_rem itself [s] and a route's cost is its time in the same model:
the first leg costs exactly that leg's T_local (before the cap), every later leg
||c_i - c_j|| / v_max (the heading on arrival is not known; d / v_max is the reach bound minimised
over headings) plus the dwell of the region it enters.  The dwell is a node cost; the OP solver
works on a symmetric edge matrix, so it is split evenly over the two edges at each routed node, the
vehicle side of the first leg keeping the whole reach time and the free path end taking the last
half (:func:`op_costs`): a route's cost is then exactly sum(reach/travel) + sum(dwell).

Nothing here is a new parameter: dt, v_max, omega_max (vehicle), L_DLC (sensors.dlc.side) and the
belief's layers.  Every function is vectorised over the regions and the cells (bincounts over the
graph's label images), so the mode adds a few milliseconds to a global call.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from himos_core.params.problem import DlcParams, VehicleParams
from himos_core.vehicle import reach_time_lower_bound
from himos_planning.global_planner.graph import MultiResolutionGraph

__all__ = ["VehicleModel", "vehicle_model_of", "expected_unsampled_targets", "dwell_time", "reach_time",
           "t_local_dynamics", "op_costs", "route_time"]

#: rounding guard on whole steps: 1e-9 of a step absorbs float noise in T / dt, never a real step
_STEP_EPS = 1e-9


@dataclass(frozen=True)
class VehicleModel:
    """What the mode reads of the vehicle and its DLC (Tab. I): dt, v_max, omega_max, L_DLC."""

    dt: float = VehicleParams.dt
    v_max: float = VehicleParams.v_max
    omega_max: float = VehicleParams.omega_max
    dlc_side: float = DlcParams.side


def vehicle_model_of(params) -> VehicleModel:
    """The :class:`VehicleModel` of a ``Params``-like object; Tab. I for whatever it lacks (a bare
    ``GlobalPlannerParams`` or mapping, as the global planner's tests pass)."""
    vehicle = getattr(params, "vehicle", None)
    sensors = getattr(params, "sensors", None)
    dlc = getattr(sensors, "dlc", None)
    base = VehicleModel()
    return VehicleModel(dt=float(getattr(vehicle, "dt", base.dt)), v_max=float(getattr(vehicle, "v_max", base.v_max)),
                        omega_max=float(getattr(vehicle, "omega_max", base.omega_max)),
                        dlc_side=float(getattr(dlc, "side", base.dlc_side)))


def _coral_layers(belief, n_cells: int) -> tuple[np.ndarray, np.ndarray]:
    """(B^C = sigma(l^C), not-yet-under-the-DLC mask) as flat arrays of the belief."""
    if not (hasattr(belief, "l_c") and hasattr(belief, "dlc_covered")):
        raise ValueError("t_local_mode 'dynamics' needs the belief's coral layer l^C and DLC mask xi "
                         "(a Belief), not a bare substrate array")
    l_c = np.asarray(belief.l_c, dtype=np.float64).ravel()
    open_ = ~np.asarray(belief.dlc_covered, dtype=bool).ravel()
    if l_c.shape[0] != n_cells or open_.shape[0] != n_cells:
        raise ValueError(f"belief has {l_c.shape[0]} cells, grid has {n_cells}")
    return 0.5 * (1.0 + np.tanh(0.5 * l_c)), open_


def expected_unsampled_targets(graph: MultiResolutionGraph, ids: np.ndarray, mu: np.ndarray, belief,
                               substrate: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(N_v, unsampled cells of v) for the regions ``ids`` (module docstring): over v's cells the DLC
    has not seen, the sum of B^C_j B^S_j for a micro region (= P(c_j = 1 | z), the belief's own
    target probability) and clip(mu_v, 0, 1) x the sum of B^C_j for a macro region.  ``mu``: the GP
    mean of ``ids``; ``substrate``: B^S per cell (default: the belief's).  Bincounts, no cell loop."""
    ids = np.asarray(ids, dtype=np.int64)
    mu = np.asarray(mu, dtype=np.float64)
    b_c, open_ = _coral_layers(belief, graph.grid.size)
    n_open = open_.astype(np.float64)
    micro = ids >= graph.n_macro
    n_exp = np.zeros(ids.size)
    cnt = np.zeros(ids.size)
    if micro.any():
        b_s = np.asarray(belief.substrate_prob() if substrate is None else substrate, dtype=np.float64).ravel()
        w = np.where(open_, b_c * b_s, 0.0)
        n_exp[micro] = np.bincount(graph.micro_label, weights=w, minlength=graph.n_all)[ids[micro]]
        cnt[micro] = np.bincount(graph.micro_label, weights=n_open, minlength=graph.n_all)[ids[micro]]
    if not micro.all():
        macro = ~micro
        w = np.where(open_, b_c, 0.0)
        n_exp[macro] = (np.clip(mu[macro], 0.0, 1.0)
                        * np.bincount(graph.macro_label, weights=w, minlength=graph.n_all)[ids[macro]])
        cnt[macro] = np.bincount(graph.macro_label, weights=n_open, minlength=graph.n_all)[ids[macro]]
    return n_exp, cnt


def dwell_time(n_targets: np.ndarray, open_cells: np.ndarray, resolution: float, model: VehicleModel) -> np.ndarray:
    """T_dwell [s] in whole steps, rounded down: min(N L_DLC / v, A_open / (L_DLC v)) (module docstring)."""
    per_target = model.dlc_side / model.v_max                          # one footprint length of flight
    sweep = np.asarray(open_cells, dtype=np.float64) * resolution ** 2 / (model.dlc_side * model.v_max)
    t = np.minimum(np.asarray(n_targets, dtype=np.float64) * per_target, sweep)
    return model.dt * np.floor(t / model.dt + _STEP_EPS)


def reach_time(pose, centres: np.ndarray, radii: np.ndarray, model: VehicleModel) -> np.ndarray:
    """T_reach [s] in whole steps, rounded up: the forward-flight bound to each region's square."""
    t = reach_time_lower_bound(pose, centres, radii, model.v_max, model.omega_max)
    return model.dt * np.ceil(t / model.dt - _STEP_EPS)


def t_local_dynamics(t_reach: float, t_dwell: float, t_remaining: float) -> float:
    """T_local = T_reach + T_dwell (both already in whole steps), at most T_rem."""
    return float(min(float(t_reach) + float(t_dwell), max(float(t_remaining), 0.0)))


def op_costs(t_reach: np.ndarray, t_dwell: np.ndarray, centre_dist: np.ndarray,
             v_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(start, edge, end) costs [s] of the OP in this mode, symmetric (module docstring, D_rem).

    ``start[j]`` = T_reach_j + T_dwell_j / 2, ``edge[i, j]`` = ||c_i - c_j|| / v_max +
    (T_dwell_i + T_dwell_j) / 2, ``end[j]`` = T_dwell_j / 2, so the open path s -> j_1 -> ... -> j_K
    costs T_reach_{j_1} + sum_k ||c_{j_k} - c_{j_k+1}|| / v_max + sum_k T_dwell_{j_k}; a single node j
    costs start + end = its T_local before the cap.
    """
    half = 0.5 * np.asarray(t_dwell, dtype=np.float64)
    edge = np.asarray(centre_dist, dtype=np.float64) / v_max + (half[:, None] + half[None, :])
    return np.asarray(t_reach, dtype=np.float64) + half, edge, half.copy()


def route_time(start: np.ndarray, edge: np.ndarray, end: np.ndarray, route) -> float:
    """The time cost [s] of the open path through ``route`` (indices into the cost arrays)."""
    route = np.asarray(route, dtype=np.int64)
    if route.size == 0:
        return 0.0
    return float(start[route[0]] + edge[route[:-1], route[1:]].sum() + end[route[-1]])

