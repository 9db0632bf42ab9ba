"""HIMoS Global Planner (Sec. IV, Alg. 1), ROS-free.

* :mod:`.graph`      adaptive multi-resolution graph, IsBlockObserved / SplitMacroBlock (lines 1-5)
* :mod:`.node_stats` AggregateNodeStats: rho_i, nu_i^2 of the micro nodes (line 6)
* :mod:`.gp`         heteroscedastic GP, TrainGP and the posterior mu_i, sigma_i^2 (line 7)
* :mod:`.reward`     CalcInfoReward, Eq. (5) (lines 8-9)
* :mod:`.op`         SolveOP: ILS with GRASP construction (line 11), one module per stage, its moves
  compiled in :mod:`.op.compiled`; :mod:`.op.exact` the exact solvers of the tests
* :mod:`.planner`    GlobalPlanner.plan -> Directive(v_next, T_local, ...) (lines 10-13); Directive,
  PlanStats and HasReached are :mod:`himos_core.planner_api`
* :mod:`.time_budget` ``t_local_mode: dynamics`` (issue 26): T_local and the OP's costs from the vehicle model
* :mod:`.params`     GlobalPlannerParams and its validating loader
"""
from himos_planning.global_planner.gp import GPModel, sq_exp_kernel, train_gp
from himos_planning.global_planner.graph import MACRO, MICRO, MultiResolutionGraph, Node
from himos_planning.global_planner.node_stats import NodeStats, aggregate_node_stats, belief_layers
from himos_planning.global_planner.op.exact import solve_op_brute_force, solve_op_exact
from himos_planning.global_planner.op.ils import solve_op
from himos_planning.global_planner.op.problem import OPResult, path_length
from himos_planning.global_planner.params import GlobalPlannerParams, ParamError, global_params_from_dict
from himos_planning.global_planner.planner import GlobalPlanner
from himos_planning.global_planner.reward import area_weight, calc_info_reward

__all__ = [
    "GlobalPlanner", "GlobalPlannerParams", "global_params_from_dict", "ParamError",
    "MultiResolutionGraph", "Node", "MACRO", "MICRO", "NodeStats", "aggregate_node_stats", "belief_layers",
    "GPModel", "train_gp", "sq_exp_kernel", "calc_info_reward", "area_weight",
    "OPResult", "solve_op", "solve_op_brute_force", "solve_op_exact", "path_length",
]
