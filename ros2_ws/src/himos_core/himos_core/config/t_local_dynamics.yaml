# Does the dynamics-aware local time budget beat the paper's c-rule? (issue 26, item 2;
# `himos tune --file <this> --out results/t_local_dynamics`).  The tuning procedure's runs and
# statistics (himos_sim/experiments/tuning.py), on the six medium and hard tuning maps x 4 starts,
# 2000 s (the protocol's budget), same seeds: candidate 0 = the parameter file (t_local_mode: paper,
# Alg. 1's D_rem = T_rem / c and T_local = c ||e_next||), candidate 1 = the vehicle-model rule
# (global_planner/time_budget.py).  24 pairs; summary.md pairs them at 500 / 1000 / 1500 / 2000 s and
# gives the directives timed out, the global calls and the solve times per mission.
runs:
  maps: [paper_tune_medium_01, paper_tune_medium_02, paper_tune_medium_03,
         paper_tune_hard_01, paper_tune_hard_02, paper_tune_hard_03]
  starts: [0, 1, 2, 3]
  budget_s: 2000.0
planners:
  himos:
    - {}
    - {global_planner.t_local_mode: dynamics}
