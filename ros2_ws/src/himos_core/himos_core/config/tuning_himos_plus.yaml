# Issue 36: HIMoS+'s candidates, each measured on its own against HIMoS (the paper's planner,
# candidate 0 = the parameter file), then combined (= the himos_plus section), by the procedure of
# tuning.yaml: `himos tune --file this --out results/tuning_himos_plus`.  Tuning maps only.
runs:
  # chosen: the maps and starts of issue 26's pairing (t_local_dynamics.yaml), where HIMoS's slow
  # start and its timeouts were measured; 2000 s so the summary pairs 1000 / 1500 / 2000 s and
  # the mission, and gives each candidate's lower tail.
  maps: [paper_tune_medium_01, paper_tune_medium_02, paper_tune_medium_03,
         paper_tune_hard_01, paper_tune_hard_02, paper_tune_hard_03]
  starts: [0, 1, 2, 3]
  budget_s: 2000.0
goals:                      # issue 36's, judged per candidate in the summary
  not_worse_at_end: -0.01   # at 2000 s the 95 % interval's lower end above -0.01
  better_at: [1000, mission]   # significantly ahead at 1000 s and over the mission
  worst_at_least: 0.75
planners:
  himos:
    - {}
    - {global_planner.reward_mode: unsampled}                                  # 1. what is left to find
    - {global_planner.gp_prior_mode: empirical}                                # 2. the reef's base rate
    - {global_planner.t_local_mode: dynamics, global_planner.timeout_mode: keep}   # 3. dynamics, timeouts kept
    - {local_planner.h_min: 8, local_planner.h_max: 8}                         # 4. the fixed short horizon
    - {global_planner.reward_mode: unsampled, global_planner.gp_prior_mode: empirical,
       global_planner.t_local_mode: dynamics, global_planner.timeout_mode: keep,
       local_planner.h_min: 8, local_planner.h_max: 8}                         # all: the himos_plus section
