# The fair-tuning procedure of issue 14 (`himos tune`, himos_planning/experiments/tuning.py).
#
# Every value the paper leaves open is chosen on the tuning maps only (`himos maps list --suite
# tuning`: same generator as the paper suite, other seeds; never evaluated), by one procedure for
# every planner: the same runs (maps x starts x budget, seeds derived as in `himos bench`), the
# same number of candidate settings, the winner = the highest mean final ratio over those runs,
# compared paired (same map/start/seed) against candidate 0 = the current parameter file.  A
# candidate is a set of overrides 'section.field: value' on top of the parameter file.  The
# parameter file then records, next to each tuned value, the tuning set, the alternatives and
# their figures (results/tuning/summary.md).
runs:
  maps: [paper_tune_medium_01, paper_tune_medium_02, paper_tune_medium_03,
         paper_tune_hard_01, paper_tune_hard_02, paper_tune_hard_03]
  starts: [0]
  # chosen: half the protocol budget; the budget binds on these maps at 1000 s (t_sweep 1086-1474 s),
  # so settings that waste time show, at half the cost of 2000 s runs.
  budget_s: 1000.0
# chosen: 4 candidates for every planner that has open values (MCTS and With Prior: 2 x 2 grids
# over the two open values with the most evidence of mattering).
planners:
  # HIMoS (issue 15): the terminal weight, which the paper does not give, and the GP prior mean of the
  # code before issue 15 against the paper's zero.  This round ran at commit 6c7b9fa, when the
  # parameter file (candidate 0) had w_terminal = 10; candidate 2 (w = 1) won and is the file's value
  # since, so a new round must first change this list (its records keep their overrides).
  himos:
    - {}
    - {local_planner.w_terminal: 3.0}
    - {local_planner.w_terminal: 1.0}
    - {global_planner.gp_prior_mean: 0.5}
  # MCTS (issue 24): this round ran at commit 5a7c73a with the compiled sequential search, when the
  # file had c_uct 1.0, info_weight 0.1; candidate 3 won and is the file's value since, so a new
  # round must first change this list.
  mcts:                     # the faithful 600 simulations; the earlier 80-simulation sweep hinted at both
    - {}
    - {mcts.c_uct: 0.5}
    - {mcts.info_weight: 0.03}
    - {mcts.c_uct: 0.5, mcts.info_weight: 0.03}
  with_prior:               # its open values are the offline solve's split and effort; tuned: ils_grasp_starts 8 (himos_params.yaml)
    - {}
    - {with_prior.ils_share: 0.25}
    - {with_prior.ils_grasp_starts: 8}
    - {with_prior.ils_share: 0.25, with_prior.ils_grasp_starts: 8}
  boustrophedon:            # no open value: the lanes follow from the DLC footprint (Sec. VI)
    - {}
