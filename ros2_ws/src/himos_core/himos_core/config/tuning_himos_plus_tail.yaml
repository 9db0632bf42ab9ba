# Issue 36, the lower tail: HIMoS against the chosen HIMoS+ (round 2's candidate 1 = the himos_plus section:
# tuning_himos_plus_r2.yaml, results/tuning_himos_plus_r2/summary.md) on 3 seeds x 4 starts of
# every tuning map, the issue's "at least 3 seeds x 4 starts on each tuning map".  The first seed
# is each map/start's derived one, so rounds 1 and 2 already flew it (candidate 0's runs and
# round 2's candidate 1's are copied into the folder); seeds 1 and 2 are new:
# `himos tune --file this --out results/tuning_himos_plus_tail`.  Tuning maps only.
runs:
  maps: [paper_tune_medium_01, paper_tune_medium_02, paper_tune_medium_03,
         paper_tune_hard_01, paper_tune_hard_02, paper_tune_hard_03]
  starts: [0, 1, 2, 3]
  seeds: [derived, 1, 2]
  budget_s: 2000.0
goals:
  not_worse_at_end: -0.01
  better_at: [1000, mission]
  worst_at_least: 0.75
planners:
  himos:
    - {}
    - {global_planner.reward_mode: unsampled,
       global_planner.t_local_mode: dynamics, global_planner.timeout_mode: keep}
