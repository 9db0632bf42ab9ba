# Issue 35: With Prior's route budget, tuned by the procedure of tuning.yaml (`himos tune --file
# this --out results/tuning_with_prior_route`): tuning maps only, candidate 0 = the parameter file,
# the winner = the highest mean final ratio, paired against candidate 0.
#
# A round of its own, like issue 15's and issue 26's: With Prior's solver effort was tuned in
# tuning.yaml's round; this one tunes the value that round did not know was open, the route's
# time-allocation factor route_c (D = T_total / route_c, T_local = route_c ||e_next||).
runs:
  maps: [paper_tune_medium_01, paper_tune_medium_02, paper_tune_medium_03,
         paper_tune_hard_01, paper_tune_hard_02, paper_tune_hard_03]
  # chosen: two opposite corners per map (12 pairs per candidate), the protocol's 2000 s, so the
  # summary pairs the ratio at 1000 / 1500 / 2000 s and over the mission.
  starts: [0, 2]
  budget_s: 2000.0
planners:
  with_prior:
    - {}                                  # route_c = c = 6: the paper's reading, the first reference set
    - {with_prior.route_c: 4.0}
    - {with_prior.route_c: 3.0}
    - {with_prior.route_c: 2.5}
    - {with_prior.route_c: 2.0}
    # the re-solve variant: the paper's factor, the route solved again when exhausted or 100 s
    # ahead of schedule (chosen: ~3-5 directives of 20-35 s)
    - {with_prior.resolve_ahead_s: 100.0}
