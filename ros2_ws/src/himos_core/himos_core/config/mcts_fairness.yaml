# Is the batched MCTS search (virtual loss) as strong as sequential UCT over whole missions?
# (issue 23, item 3; `himos tune --file <this> --out results/mcts_fairness`).  The tuning
# procedure's runs and statistics (himos_sim/experiments/tuning.py), on the hard tuning maps only:
# candidate 0 = the parameter file (batch 1, sequential UCT, the faithful setting), candidate 1
# = the batch of 20 that the numpy search used for speed.  600 simulations (mcts), 2000 s, so the
# missions reach the plateau after the first island is depleted, where a weaker search shows.
runs:
  maps: [paper_tune_hard_01, paper_tune_hard_02, paper_tune_hard_03]
  starts: [0, 1, 2, 3]
  budget_s: 2000.0
planners:
  mcts:
    - {}
    - {mcts.batch: 20}
