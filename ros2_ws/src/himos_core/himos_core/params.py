"""The HIMoS parameter file (Tab. I plus the values the paper leaves open).

One YAML file, ``config/himos_params.yaml`` inside this package, is read by the batch runner
and by every node, so both run with the same numbers.  :func:`load_params` turns it into
frozen dataclasses and rejects a broken file with one :class:`ParamError` line that names the
file, the key and the problem.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import yaml


class ParamError(ValueError):
    """A parameter file or value is invalid; the message is one line naming the problem."""


@dataclass(frozen=True)
class WorldParams:
    resolution: float = 0.25

    def check(self) -> None:
        _positive("world.resolution", self.resolution)


@dataclass(frozen=True)
class VehicleParams:
    dt: float = 0.5
    v_max: float = 0.5
    omega_max: float = 1.0
    # Real time: the vehicle controller never executes a command longer than this after the
    # moment it was stamped for; a step whose own command is missing holds the last one only
    # until then, and the vehicle stops after (himos_sim/nodes/sim_node.py).
    cmd_timeout: float = 1.0

    def check(self) -> None:
        _positive("vehicle.dt", self.dt)
        _positive("vehicle.v_max", self.v_max)
        _positive("vehicle.omega_max", self.omega_max)
        _positive("vehicle.cmd_timeout", self.cmd_timeout)


@dataclass(frozen=True)
class ScoutingSensorParams:
    """A sector sensor with linear error profile: P_TP = 1 - a d/R, P_FP = a d/R (Tab. I)."""

    range: float
    fov_deg: float
    error_slope: float

    @property
    def half_fov(self) -> float:
        return math.radians(self.fov_deg) / 2.0

    def check(self, name: str) -> None:
        _positive(f"sensors.{name}.range", self.range)
        if not 0.0 < self.fov_deg <= 360.0:
            raise ParamError(f"sensors.{name}.fov_deg must be in (0, 360], got {self.fov_deg}")
        # P_TP > P_FP at every distance d <= R keeps each observation informative.
        if not 0.0 <= self.error_slope < 0.5:
            raise ParamError(f"sensors.{name}.error_slope must be in [0, 0.5), got {self.error_slope}")


@dataclass(frozen=True)
class DlcParams:
    side: float = 1.0

    def check(self) -> None:
        _positive("sensors.dlc.side", self.side)


@dataclass(frozen=True)
class SensorParams:
    fls: ScoutingSensorParams = ScoutingSensorParams(range=6.0, fov_deg=90.0, error_slope=0.1)
    flc: ScoutingSensorParams = ScoutingSensorParams(range=2.5, fov_deg=60.0, error_slope=0.15)
    dlc: DlcParams = DlcParams()

    def check(self) -> None:
        self.fls.check("fls")
        self.flc.check("flc")
        self.dlc.check()


@dataclass(frozen=True)
class BeliefParams:
    prior: float = 0.5
    l_min: float = -6.9
    l_max: float = 6.9

    def check(self) -> None:
        if not 0.0 < self.prior < 1.0:
            raise ParamError(f"belief.prior must be in (0, 1), got {self.prior}")
        if not self.l_min < 0.0 < self.l_max:
            raise ParamError(f"belief.l_min < 0 < belief.l_max required, got [{self.l_min}, {self.l_max}]")


@dataclass(frozen=True)
class LocalPlannerParams:
    """Sec. V: weights of Tab. I and the values the paper leaves open (see the YAML comments)."""

    w_sub: float = 1.0
    w_search: float = 10.0
    w_samp: float = 5.0
    delta: float = 0.8
    n_exec: int = 4
    pool_factor: int = 4
    gamma_d: float = 4.0
    gamma_a: float = 20.0
    epsilon: float = 0.1
    eta_down: float = 1.0
    lambda_samp: float = 1.0
    d_floor: float = 0.25
    h_max: int = 60
    h_min: int = 8
    w_energy: float = 0.1
    w_jerk: float = 0.1
    w_terminal: float = 1.0
    cull_sigmas: float = 14.0
    work_budget: float = 8.0e5
    max_wall_time: float = 3.0
    max_iter: int = 100
    tol: float = 1e-4

    def check(self) -> None:
        for name in ("w_sub", "w_search", "w_samp", "w_energy", "w_jerk", "w_terminal"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ParamError(f"local_planner.{name} must be a non-negative number, got {getattr(self, name)}")
        for name in ("gamma_d", "gamma_a", "epsilon", "eta_down", "lambda_samp", "d_floor", "cull_sigmas",
                     "max_wall_time", "tol"):
            _positive(f"local_planner.{name}", getattr(self, name))
        if not (math.isfinite(self.work_budget) and self.work_budget >= 0):
            raise ParamError(f"local_planner.work_budget must be a non-negative number (0 = off), "
                             f"got {self.work_budget}")
        if not 0.0 < self.delta < 1.0:
            raise ParamError(f"local_planner.delta must be in (0, 1), got {self.delta}")
        for name in ("n_exec", "pool_factor", "h_max", "h_min", "max_iter"):
            v = getattr(self, name)
            if v != int(v) or v < 1:
                raise ParamError(f"local_planner.{name} must be a positive integer, got {v}")
        if not self.n_exec <= self.h_min <= self.h_max:
            raise ParamError(
                f"local_planner: n_exec <= h_min <= h_max required, got {self.n_exec}, {self.h_min}, {self.h_max}")


_GP_PREFIX = "global_planner"
#: ``global_planner.t_local_mode``: Alg. 1's c-rule (the paper, the default) or the vehicle-model rule
#: of issue 26 (the paper's Sec. VII future work).
T_LOCAL_MODES = ("paper", "dynamics")
#: Beyond the paper (issue 36, HIMoS+; himos_planning/global_planner/unsampled.py).
REWARD_MODES = ("paper", "unsampled")
GP_PRIOR_MODES = ("fixed", "empirical")
TIMEOUT_MODES = ("drop", "keep")


@dataclass(frozen=True)
class GlobalPlannerParams:
    """Global Planner settings.  Lengths in m, times in s.

    Graph (Sec. IV-A)
        ``macro_size`` / ``micro_size``: side of the macro / micro regions (Tab. I: 4 m / 2 m);
        a macro region splits into 2 x 2 micro regions, so ``macro_size == 2 * micro_size``.
        ``split_threshold``: ``IsBlockObserved`` is true when the mean Bernoulli variance
        B^S (1 - B^S) over the macro region's cells is *strictly below* this value.
    GP (Sec. IV-B)
        Squared-exponential kernel ``k(p, q) = gp_signal_variance exp(-|p - q|^2 / (2 l^2))``
        with ``l = gp_length_scale``; constant prior mean ``gp_prior_mean`` (subtracted from
        rho before the solve and added back); ``gp_jitter`` is added to the diagonal of K + R.
    Reward and OP (Sec. IV-C, Eq. 5)
        ``beta``: UCB weight (Tab. I: 0.6).  ``c``: time-allocation factor, D_rem = T_rem / c,
        T_local = c ||e_next|| (Tab. I: 6).  ``t_local_min``: floor on T_local when v_next is
        (almost) under the vehicle.
    Local time budget (issue 26)
        ``t_local_mode``: ``"paper"`` (Alg. 1: D_rem = T_rem / c, T_local = c ||e_next|| with
        ``t_local_min``; the default) or ``"dynamics"`` (T_local = the vehicle's reach time to
        v_next's region + the dwell its expected unsampled targets need, and the OP's route cost
        in seconds under the budget T_rem; ``global_planner/time_budget.py``).
    Beyond the paper (issue 36; the ``himos_plus`` section picks them, ``himos`` keeps the paper's)
        ``reward_mode``: ``"paper"`` (Eq. 5) or ``"unsampled"`` (a region's expected targets not
        yet under the DLC, plus beta sigma in the same unit).  ``gp_prior_mode``: ``"fixed"``
        (``gp_prior_mean``) or ``"empirical"`` (the mean observed substrate density).
        ``timeout_mode``: ``"drop"`` (Alg. 1 as the paper flies it: a region whose T_local ran out is
        visited) or ``"keep"`` (it stays in the OP, its reward scaled by the share of it the DLC has
        not seen, until its second timeout).
    HasReached
        The vehicle has reached v_next when it enters its region: ``max(|dx|, |dy|) <=
        max(reach_radius_factor * half_size, reach_min_radius)`` (dx, dy = p - v_next).
    ILS (SolveOP)
        ``grasp_starts`` randomised greedy constructions (the first one pure greedy), each with
        a restricted candidate list of the ``grasp_rcl_size`` best reward / insertion-cost
        ratios; then at most ``ils_max_iterations`` perturbation + local-search rounds, stopping
        after ``ils_patience`` rounds without improvement or once ``ils_work_budget`` million
        cost-matrix entries have been evaluated (a deterministic CPU-time proxy: small
        instances run all rounds, 700-node ones a few dozen); ``perturb_max`` is the largest
        number of nodes a perturbation drops.  ``ils_time_cap`` is a wall-clock safety stop
        (results are deterministic as long as it does not bind).
    ``seed``: default ILS seed when :class:`GlobalPlanner` is built without one; every
        ``plan()`` call draws from a fresh generator seeded with it, so a call's result depends
        only on its inputs and the graph state.
    """

    # graph (Tab. I)
    macro_size: float = 4.0
    micro_size: float = 2.0
    split_threshold: float = 0.10
    # GP
    gp_length_scale: float = 4.0
    gp_signal_variance: float = 0.25
    gp_prior_mean: float = 0.0
    gp_jitter: float = 1e-8
    # reward / OP (Tab. I)
    beta: float = 0.6
    c: float = 6.0
    t_local_min: float = 12.0
    t_local_mode: str = "paper"
    reward_mode: str = "paper"
    gp_prior_mode: str = "fixed"
    timeout_mode: str = "drop"
    # HasReached
    reach_radius_factor: float = 1.0
    reach_min_radius: float = 0.5
    # ILS
    grasp_starts: int = 2
    grasp_rcl_size: int = 3
    ils_max_iterations: int = 200
    ils_patience: int = 50
    perturb_max: int = 4
    ils_work_budget: float = 15.0
    ils_time_cap: float = 0.3
    seed: int = 0

    def check(self) -> None:
        """Raise :class:`ParamError` (one line, naming the key) if a value is invalid."""
        for name in ("macro_size", "micro_size", "gp_length_scale", "gp_signal_variance", "c",
                     "reach_radius_factor", "ils_work_budget", "ils_time_cap"):
            _gp_positive(name, getattr(self, name))
        for name in ("beta", "gp_jitter", "t_local_min", "reach_min_radius"):
            _gp_non_negative(name, getattr(self, name))
        if self.t_local_mode not in T_LOCAL_MODES:
            raise ParamError(f"{_GP_PREFIX}.t_local_mode must be one of {', '.join(map(repr, T_LOCAL_MODES))}, "
                             f"got {self.t_local_mode!r}")
        for name, modes in (("reward_mode", REWARD_MODES), ("gp_prior_mode", GP_PRIOR_MODES),
                            ("timeout_mode", TIMEOUT_MODES)):
            if getattr(self, name) not in modes:
                raise ParamError(f"{_GP_PREFIX}.{name} must be one of {', '.join(map(repr, modes))}, "
                                 f"got {getattr(self, name)!r}")
        if abs(self.macro_size - 2.0 * self.micro_size) > 1e-9 * self.macro_size:
            raise ParamError(
                f"{_GP_PREFIX}.macro_size must be twice micro_size (a macro region splits into 2 x 2 micro "
                f"regions), got {self.macro_size} and {self.micro_size}")
        # Bernoulli variance lies in [0, 0.25]; a threshold above 0.25 would split every region
        # before any observation.
        if not (_gp_finite(self.split_threshold) and 0.0 < self.split_threshold <= 0.25):
            raise ParamError(f"{_GP_PREFIX}.split_threshold must be in (0, 0.25], got {self.split_threshold!r}")
        if not (_gp_finite(self.gp_prior_mean) and 0.0 <= self.gp_prior_mean <= 1.0):
            raise ParamError(f"{_GP_PREFIX}.gp_prior_mean must be in [0, 1], got {self.gp_prior_mean!r}")
        if self.gp_jitter > 1e-3 * self.gp_signal_variance:
            raise ParamError(f"{_GP_PREFIX}.gp_jitter must be at most 1e-3 * gp_signal_variance, got {self.gp_jitter!r}")
        for name, low in (("grasp_starts", 1), ("grasp_rcl_size", 1), ("ils_max_iterations", 0),
                          ("ils_patience", 1), ("perturb_max", 1), ("seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ParamError(f"{_GP_PREFIX}.{name} must be an integer >= {low}, got {value!r}")


def _gp_finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _gp_positive(name: str, value: Any) -> None:
    if not (_gp_finite(value) and value > 0):
        raise ParamError(f"{_GP_PREFIX}.{name} must be a positive finite number, got {value!r}")


def _gp_non_negative(name: str, value: Any) -> None:
    if not (_gp_finite(value) and value >= 0):
        raise ParamError(f"{_GP_PREFIX}.{name} must be a non-negative finite number, got {value!r}")


#: planner registry name of each MCTS setting -> the MctsParams field with its simulations per decision
MCTS_SIMS_FIELD = {"mcts": "sims", "mcts_cheap": "sims_cheap", "mcts_deep": "sims_deep"}


@dataclass(frozen=True)
class MctsParams:
    """The MCTS baseline (Sec. VI, Tab. I action space): UCT over simulated sensing futures.

    ``sims`` simulations per decision (the paper-faithful default: what 0.5 s buys on the
    reference machine; 0 = stop on the wall clock after ``time_budget_s`` instead), ``sims_cheap``
    for large sweeps, ``sims_deep`` for the check whether more search removes the plateau;
    ``depth`` steps per simulation (tree + rollout), ``discount`` per step, ``c_uct`` the UCB1
    constant on min-max normalised values, ``info_weight`` the weight of the FLC information gain
    [targets per nat] and ``fls_weight`` that of the FLS gain relative to the FLC one;
    ``rollout_forward`` the probability that the rollout policy surges straight on;
    ``heading_bins`` the heading quantisation of the precomputed FOV tables; ``batch`` the
    simulations that descend the tree together (virtual loss) and are simulated as one numpy
    batch (1 = plain sequential UCT).
    """

    sims: int = 600
    sims_cheap: int = 120
    sims_deep: int = 2400
    time_budget_s: float = 0.5
    depth: int = 12
    discount: float = 0.95
    c_uct: float = 1.0
    info_weight: float = 0.1
    fls_weight: float = 0.1
    rollout_forward: float = 0.5
    heading_bins: int = 72
    batch: int = 1

    def check(self) -> None:
        for name, low in (("sims", 0), ("sims_cheap", 1), ("sims_deep", 1), ("depth", 1),
                          ("heading_bins", 8), ("batch", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ParamError(f"mcts.{name} must be an integer >= {low}, got {v!r}")
        for name in ("time_budget_s", "c_uct"):
            _positive(f"mcts.{name}", getattr(self, name))
        for name in ("info_weight", "fls_weight"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ParamError(f"mcts.{name} must be a non-negative number, got {v!r}")
        if not 0.0 < self.discount <= 1.0:
            raise ParamError(f"mcts.discount must be in (0, 1], got {self.discount}")
        for name in ("rollout_forward",):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                raise ParamError(f"mcts.{name} must be in [0, 1], got {v!r}")


@dataclass(frozen=True)
class WithPriorParams:
    """The With Prior upper bound (Sec. VI): one offline orienteering route on the true density.

    The project's ILS (GRASP starts ``ils_grasp_starts``, at most ``ils_max_iterations`` rounds,
    ``ils_patience`` rounds without improvement, ``ils_work_budget`` million cost-matrix
    entries - deterministic effort limits, far above the online planner's), then OR-Tools'
    guided local search from its route, for ``ortools_solution_limit`` solutions (counted work:
    the route repeats on any machine and can be cached); ``safety_limit_s`` is then the
    wall-clock safety net of the whole solve, never meant to bind.  With
    ``ortools_solution_limit`` 0 (the paper's literal rule) ``time_limit_s`` (the paper: a
    generous 100 s) is the compute limit instead: the ILS may use up to ``ils_share`` of it,
    the GLS the rest.

    ``route_c`` (issue 35) is the route's own time-allocation factor: the route is solved under
    D = T_total / route_c and each directive gets T_local = route_c ||e_next||.  The paper gives
    With Prior no value; ``with_prior_paper`` flies the literal reading, route_c = c.
    ``resolve_ahead_s`` > 0 re-solves the route on the true prior from the current pose, with the
    time left and without the regions already left, when the route is exhausted or the vehicle
    is more than that many seconds ahead of the route's schedule (0: never, the paper).
    """

    time_limit_s: float = 100.0
    ils_share: float = 0.5
    ils_grasp_starts: int = 4
    ils_max_iterations: int = 10000
    ils_patience: int = 2000
    ils_work_budget: float = 10000.0
    ortools_solution_limit: int = 0
    safety_limit_s: float = 1000.0
    route_c: float = 6.0
    resolve_ahead_s: float = 0.0

    def check(self) -> None:
        _positive("with_prior.time_limit_s", self.time_limit_s)
        _positive("with_prior.route_c", self.route_c)
        if not (math.isfinite(self.resolve_ahead_s) and self.resolve_ahead_s >= 0.0):
            raise ParamError(f"with_prior.resolve_ahead_s must be a number of seconds >= 0, got {self.resolve_ahead_s}")
        _positive("with_prior.safety_limit_s", self.safety_limit_s)
        _positive("with_prior.ils_work_budget", self.ils_work_budget)
        if not 0.0 < self.ils_share < 1.0:
            raise ParamError(f"with_prior.ils_share must be in (0, 1), got {self.ils_share}")
        for name, low in (("ils_grasp_starts", 1), ("ils_max_iterations", 0), ("ils_patience", 1),
                          ("ortools_solution_limit", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ParamError(f"with_prior.{name} must be an integer >= {low}, got {v!r}")


@dataclass(frozen=True)
class HimosPlusParams:
    """HIMoS+ (issue 36, beyond the paper): which of the global planner's modes and which local
    horizon the ``himos_plus`` planner flies (hierarchy.HimosPlus).  The fields mirror
    :class:`GlobalPlannerParams`' ``reward_mode``, ``gp_prior_mode``, ``t_local_mode`` and
    ``timeout_mode``; ``h_fixed`` > 0 flies H = h_fixed steps every cycle (0: the paper's
    adaptive H = T_local / dt within [h_min, h_max])."""

    reward_mode: str = "unsampled"
    gp_prior_mode: str = "empirical"
    t_local_mode: str = "dynamics"
    timeout_mode: str = "keep"
    h_fixed: int = 8

    def check(self) -> None:
        for name, modes in (("reward_mode", REWARD_MODES), ("gp_prior_mode", GP_PRIOR_MODES),
                            ("t_local_mode", T_LOCAL_MODES), ("timeout_mode", TIMEOUT_MODES)):
            if getattr(self, name) not in modes:
                raise ParamError(f"himos_plus.{name} must be one of {', '.join(map(repr, modes))}, "
                                 f"got {getattr(self, name)!r}")
        if isinstance(self.h_fixed, bool) or not isinstance(self.h_fixed, int) or self.h_fixed < 0:
            raise ParamError(f"himos_plus.h_fixed must be an integer >= 0, got {self.h_fixed!r}")


@dataclass(frozen=True)
class FleetParams:
    """Several vehicles over one belief (issue 38; himos_planning/fleet.py, himos_sim/runner/fleet.py).

    ``d_sep`` [m]: the least distance two vehicles may come to each other (start poses closer than
    it are refused; the result records ``min_separation_m``).  ``route_discount``: the reward
    factor of a region on another vehicle's planned route beyond its v_next (that vehicle may
    re-plan before it gets there); another vehicle's v_next itself is taken (factor 0)."""

    d_sep: float = 3.0
    route_discount: float = 0.5

    def check(self) -> None:
        _positive("fleet.d_sep", self.d_sep)
        if not (math.isfinite(self.route_discount) and 0.0 <= self.route_discount <= 1.0):
            raise ParamError(f"fleet.route_discount must be in [0, 1], got {self.route_discount!r}")


@dataclass(frozen=True)
class MountParams:
    """A sensor's mount on base_link (REP-103: x forward, y left, z up) [m, rad]: the static
    base_link -> sensor transform."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def check(self, name: str) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v):
                raise ParamError(f"frames.{name}.{f.name} must be a finite number, got {v!r}")


@dataclass(frozen=True)
class FramesParams:
    """The sensor frames of the TF tree (REP-105: map -> odom -> base_link -> fls, flc, dlc)."""

    fls: MountParams = MountParams()
    flc: MountParams = MountParams()
    dlc: MountParams = MountParams(pitch=math.pi / 2)

    def check(self) -> None:
        for f in fields(self):
            getattr(self, f.name).check(f.name)


@dataclass(frozen=True)
class Params:
    world: WorldParams = WorldParams()
    vehicle: VehicleParams = VehicleParams()
    sensors: SensorParams = SensorParams()
    frames: FramesParams = FramesParams()
    belief: BeliefParams = BeliefParams()
    global_planner: GlobalPlannerParams = GlobalPlannerParams()
    local_planner: LocalPlannerParams = LocalPlannerParams()
    mcts: MctsParams = MctsParams()
    with_prior: WithPriorParams = WithPriorParams()
    himos_plus: HimosPlusParams = HimosPlusParams()
    fleet: FleetParams = FleetParams()

    def check(self) -> None:
        for f in fields(self):
            getattr(self, f.name).check()


def _positive(key: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParamError(f"{key} must be a positive finite number, got {value!r}")


def default_params_path() -> Path:
    """The parameter file shipped with himos_core."""
    return Path(str(resources.files("himos_core") / "config" / "himos_params.yaml"))


def _build(default: Any, data: Any, where: str) -> Any:
    """A copy of dataclass instance ``default`` with the values of mapping ``data``."""
    if not isinstance(data, Mapping):
        raise ParamError(f"{where or 'top level'} must be a mapping, got {type(data).__name__}")
    names = [f.name for f in fields(default)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ParamError(f"unknown key {where + '.' if where else ''}{unknown[0]}")
    kwargs = {}
    for name in names:
        key = f"{where}.{name}" if where else name
        current = getattr(default, name)
        if name not in data:
            kwargs[name] = current
        elif dataclasses.is_dataclass(current):
            kwargs[name] = _build(current, data[name], key)
        elif isinstance(current, str):
            # a named choice (global_planner.t_local_mode): the section's check() knows the names
            if not isinstance(data[name], str):
                raise ParamError(f"{key} must be a name (a string), got {data[name]!r}")
            kwargs[name] = data[name]
        else:
            value = data[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParamError(f"{key} must be a number, got {value!r}")
            kwargs[name] = int(value) if isinstance(current, int) and float(value).is_integer() else float(value)
    return dataclasses.replace(default, **kwargs)


def section_from_dict(section: str, data: Any) -> Any:
    """Validate one block of the parameter file (``global_planner``, ``mcts``, ...) into its
    dataclass; missing keys take the defaults.  ``data`` is the block's mapping, or a whole parsed
    file with that top-level key (its other keys are then ignored)."""
    default = getattr(Params(), section)
    if data is None:
        data = {}
    if isinstance(data, Mapping) and section in data:
        data = data[section] if data[section] is not None else {}
    out = _build(default, data, section)
    out.check()
    return out


def params_from_dict(data: Mapping[str, Any]) -> Params:
    """Validate ``data`` (the parsed YAML) into :class:`Params`; missing keys take Tab. I defaults."""
    params = _build(Params(), data, "")
    params.check()
    return params


def load_params(path: str | Path | None = None) -> Params:
    """Read and validate a parameter file (default: the one shipped with himos_core)."""
    path = Path(path) if path is not None else default_params_path()
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParamError(f"{path}: cannot read parameter file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ParamError(f"{path}: not valid YAML{at}") from None
    try:
        return params_from_dict(data if data is not None else {})
    except ParamError as exc:
        raise ParamError(f"{path}: {exc}") from None

