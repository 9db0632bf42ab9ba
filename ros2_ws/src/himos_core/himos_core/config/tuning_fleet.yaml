# Issue 38: the fleet's open value, by the procedure of tuning.yaml, on the tuning maps only:
# `himos tune --file this --out results/tuning_fleet`.  fleet.route_discount prices a region on
# another vehicle's route beyond its v_next (0: taken outright, 1: not discounted); fleet.d_sep is a
# safety distance, chosen, not tuned.
runs:
  # chosen: the hard tuning maps, where allocation matters most (the reef is patchy), every start
  # set, 2 vehicles x 1000 s - the fleet benchmark's main pairing (2 x 1000 s against 1 x 2000 s).
  maps: [paper_tune_hard_01, paper_tune_hard_02, paper_tune_hard_03]
  starts: [0, 1, 2, 3]
  budget_s: 1000.0
  vehicles: 2
planners:
  himos:
    - {}                                # 0.5, the parameter file
    - {fleet.route_discount: 0.0}
    - {fleet.route_discount: 0.25}
    - {fleet.route_discount: 0.75}
    - {fleet.route_discount: 1.0}
