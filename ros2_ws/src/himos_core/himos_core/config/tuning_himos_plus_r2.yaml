# Issue 36, round 2: the candidates that met every goal alone in round 1 (tuning_himos_plus.yaml,
# results/tuning_himos_plus/summary.md: 1 unsampled reward, 3 dynamics T_local with timeouts kept),
# combined, with and without the fixed short horizon (4: no gain in ratio alone, +0.002 at 2000 s,
# but a local solve 4.6x cheaper, which a vehicle computer feels).  The empirical prior (2) is left
# out: alone it was level at 2000 s and 1500 s.  Candidate 0's runs are round 1's (the same runs,
# re-flown identical by `himos verify` at this round's code), copied into the folder:
# `himos tune --file this --out results/tuning_himos_plus_r2`.  Tuning maps only.
runs:
  maps: [paper_tune_medium_01, paper_tune_medium_02, paper_tune_medium_03,
         paper_tune_hard_01, paper_tune_hard_02, paper_tune_hard_03]
  starts: [0, 1, 2, 3]
  budget_s: 2000.0
goals:
  not_worse_at_end: -0.01
  better_at: [1000, mission]
  worst_at_least: 0.75
planners:
  himos:
    - {}
    - {global_planner.reward_mode: unsampled,
       global_planner.t_local_mode: dynamics, global_planner.timeout_mode: keep}                # 1 + 3
    - {global_planner.reward_mode: unsampled,
       global_planner.t_local_mode: dynamics, global_planner.timeout_mode: keep,
       local_planner.h_min: 8, local_planner.h_max: 8}                                         # 1 + 3 + 4
