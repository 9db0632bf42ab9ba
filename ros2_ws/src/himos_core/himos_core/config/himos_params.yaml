# HIMoS parameters: the one source of truth for the batch runner and every ROS 2 node.
# Values are from Tab. I of the paper unless a comment says "chosen"; a chosen value names why.
# Units: m, s, rad unless the key says otherwise (fov_deg).

world:
  resolution: 0.25        # m per cell (Sec. VI-A); the planners assume this value

vehicle:
  dt: 0.5                 # s, planning and sensing step (Tab. I: 2 Hz)
  v_max: 0.5              # m/s, bound on the planar speed |(v_x, v_y)| (Tab. I)
  omega_max: 1.0          # rad/s, bound on |omega| (Tab. I)
  cmd_timeout: 1.0        # chosen: s; real time, a command older than this is stale and the vehicle stops: one late step (0.5 s) is ridden out on the last command, never more than 1 s without a plan

sensors:
  fls:                    # forward-looking sonar, observes substrate s
    range: 6.0            # R [m]
    fov_deg: 90.0         # full angular span
    error_slope: 0.1      # P_TP = 1 - 0.1 d/R, P_FP = 0.1 d/R
  flc:                    # forward-looking camera, observes coral targets c
    range: 2.5
    fov_deg: 60.0
    error_slope: 0.15     # P_TP = 1 - 0.15 d/R, P_FP = 0.15 d/R
  dlc:                    # down-looking camera, noise-free (Eq. 2)
    side: 1.0             # square footprint side L_DLC [m], aligned with the heading

frames:                   # TF (REP-105): map -> odom -> base_link -> fls, flc, dlc; mounts [m, rad]
  # chosen: the sensor models put each FOV apex at the vehicle position (Sec. II-A), so no mount has
  # an offset; the FLS and FLC look along +x (forward), the DLC straight down (pitch +90 deg).
  fls: {x: 0.0, y: 0.0, z: 0.0, roll: 0.0, pitch: 0.0, yaw: 0.0}
  flc: {x: 0.0, y: 0.0, z: 0.0, roll: 0.0, pitch: 0.0, yaw: 0.0}
  dlc: {x: 0.0, y: 0.0, z: 0.0, roll: 0.0, pitch: 1.5707963267948966, yaw: 0.0}

belief:
  prior: 0.5              # P(s=1) and P(c=1 | s=1) before any observation (Sec. II-B)
  # chosen: |l| <= 6.9 is p in [0.001, 0.999]; one near-range FLS hit is worth ~6 in log-odds, so a
  # tighter bound would make a single observation final, a looser one keeps p=1 unreachable anyway.
  l_min: -6.9
  l_max: 6.9

global_planner:
  macro_size: 4.0           # Tab. I: macro region side; regions tile the map from the origin, edge ones partial
  micro_size: 2.0           # Tab. I: micro region side; a split macro region becomes 2 x 2 micro regions
  split_threshold: 0.10     # chosen: IsBlockObserved = mean Bernoulli variance B^S(1-B^S) over the region < 0.10 (0.4 x prior 0.25), i.e. ~3/4 of its cells had one reliable FLS look
  gp_length_scale: 4.0      # chosen: SE kernel length scale = macro size; empirical correlation length of 2 m substrate density on the reef maps is 2-8 m
  gp_signal_variance: 0.25  # chosen: variance of the prior B^S = 0.5 (Bernoulli), the largest a density in [0, 1] can have
  # the paper (Eq. 5's mu = k^T (K + R)^-1 rho): zero prior mean; unexplored regions earn reward through
  # sigma (beta), not through an assumed density.  Kept by tuning (results/tuning, six tuning maps,
  # 1000 s, at w_terminal = 10): prior mean 0.5 ended +0.045 [-0.067, +0.156], 3/0/3 - not shown better.
  gp_prior_mean: 0.0
  gp_jitter: 1.0e-8         # chosen: diagonal jitter on K + R for a safe Cholesky when nu^2 ~ 0; O(1e-8) effect on mu, sigma
  beta: 0.6                 # Tab. I: UCB exploration weight in r_i = (mu_i + beta sigma_i) lambda_i I(not visited)
  c: 6.0                    # Tab. I: time-allocation factor, D_rem = T_rem / c, T_local = c ||e_next||
  t_local_min: 12.0         # chosen: floor on T_local = c x micro size, for a v_next (almost) under the vehicle
  # issue 26 (the paper's Sec. VII future work): 'paper' = Alg. 1 (D_rem = T_rem / c, T_local = c ||e_next||,
  # the two lines above); 'dynamics' = T_local from the vehicle model (forward-flight reach time to v_next's
  # region under Tab. I's v_max and omega_max from the current heading, plus L_DLC / v_max per expected
  # unsampled target - B^C x B^S (observed regions) or x the GP's mu (unobserved) - at most one DLC sweep of
  # the region) and the OP's route cost in seconds under T_rem (global_planner/time_budget.py).  No new
  # value: all from Tab. I.  With Prior keeps the paper's rule in both modes (its route is the paper's OP).
  t_local_mode: paper
  # Beyond the paper (issue 36): the paper's modes here; the himos_plus section below picks its own.
  reward_mode: paper        # paper: Eq. (5); unsampled: expected targets not yet under the DLC (global_planner/unsampled.py)
  gp_prior_mode: fixed      # fixed: gp_prior_mean; empirical: the mean observed substrate density
  timeout_mode: drop        # drop: a timed-out region is visited (Alg. 1); keep: it stays, scaled by what the DLC has not seen
  reach_radius_factor: 1.0  # HasReached = entering the region (Sec. III): max(|dx|, |dy|) <= 1.0 x half-size, the region's square
  reach_min_radius: 0.5     # chosen: reach radius floor = half the DLC footprint, keeps thin edge regions reachable
  grasp_starts: 2           # chosen: randomised greedy constructions (first pure greedy); more rarely improves after ILS
  grasp_rcl_size: 3         # chosen: restricted candidate list = the 3 best reward/insertion-cost ratios
  ils_max_iterations: 200   # chosen: ILS rounds cap; small instances (<= 15 nodes) converge well within it
  ils_patience: 50          # chosen: stop after 50 rounds without improvement (exact on the brute-force test set)
  perturb_max: 4            # chosen: a perturbation drops 1..4 route nodes (segment or scattered), cycling, reset on improvement
  ils_work_budget: 15.0     # chosen: million cost-matrix entries per solve (deterministic CPU proxy, ~50-100 ms on 700 nodes)
  ils_time_cap: 0.3         # chosen: wall-clock safety stop [s] = the p95 solve-time target; results repeat unless it binds
  seed: 0                   # chosen: ILS seed when the planner is built without one; each plan() call reseeds with it

local_planner:              # Sec. V; the receding-horizon NLP
  w_sub: 1.0                # weight of substrate (FLS) entropy reduction in J_scout (Tab. I)
  w_search: 10.0            # weight of target (FLC) entropy reduction in J_scout (Tab. I)
  w_samp: 5.0               # weight of expected DLC sampling in J_samp (Tab. I)
  delta: 0.8                # candidate threshold on P(c=1) (Tab. I)
  n_exec: 4                 # steps executed per solve, 2.0 s (Tab. I)
  # chosen: 4x pooling gives 1 m cells, the DLC footprint size: coarse enough for ~1000 active
  # cells within reach of a 12 s horizon, fine enough to resolve the 2.5 m FLC sector.
  pool_factor: 4
  # chosen: a 0.25 m range transition (1/gamma_d) is a quarter of a pooled cell, so the soft FOV
  # edge still moves J smoothly as the sector sweeps over 1 m cells.
  gamma_d: 4.0
  # chosen: on cos(bearing); at the FLS half-angle (45 deg) a 10 deg step outside gives
  # alpha ~ 0.06, i.e. a transition band of about one pooled cell at mid range.
  gamma_a: 20.0
  # chosen: DLC edge softness [m]: alpha > 0.5 everywhere 0.1 m inside the square (a product of two
  # sigmoids is 0.25 at a corner), and gradients reach ~0.5 m beyond the footprint (Fig. 4a)
  # without crediting passes that miss a candidate by more than a cell.
  epsilon: 0.1
  # chosen: eta_down = lambda = 1 gives P_samp = 0.63 for one step with the cell fully inside
  # the footprint and 0.98 after the ~4 steps of one pass at v_max, so a second pass earns
  # almost nothing (the diminishing return of Eq. 9).
  eta_down: 1.0
  lambda_samp: 1.0
  # chosen: distance floor [m] in eta(d), as sqrt(d^2 + d_floor^2) (Eq. 6 diverges at d = 0 where
  # P_FP = 0); one fine cell.
  d_floor: 0.25
  # H = floor(T_local,remaining / dt) (Sec. V-E) within [h_min, h_max].  chosen: cap 60 steps (30 s,
  # 15 m at v_max), so T_local = c ||e_next|| of every hop up to 5 m (all micro and most macro hops)
  # fits in one horizon; floor = 2 x n_exec, so a plan always reaches past what it executes.
  h_max: 60
  h_min: 8
  # chosen: regulariser weights. Energy and jerk are small against J_scout/J_samp (order 1-10
  # per step) so they only smooth: a 90 deg turn at v_max costs ~1 in jerk at w_jerk = 0.1, less
  # than one sampled candidate (w_samp = 5).  The terminal cost w_terminal ||p_H - v_next||^2 [1/m^2]
  # always pulls (Sec. V-E, nlp.py); H ends at the end of T_local whenever it fits, so the weight
  # prices arriving late, not detours.  Tuned (`himos tune`, tuning.yaml, results/tuning): the six
  # tuning maps paper_tune_medium_01..03 and paper_tune_hard_01..03, start 0, 1000 s, commit 6c7b9fa.
  # Mean final ratio, paired difference against w = 10 (95 % t CI, W/T/L), directives timed out:
  #   w = 10: 0.520, -, 7.1 % (64 / 903)
  #   w =  3: 0.613, +0.093 [-0.044, +0.230], 4/0/2, 22.9 %
  #   w =  1: 0.668, +0.148 [+0.013, +0.284], 5/0/1, 35.3 %   <- chosen
  # The weaker pull lets the local planner finish sampling the coral around it before the next
  # region; it misses issue 15's aim of < 10 % timeouts, which only w = 10 met (docs/planners.md, departures).
  w_energy: 0.1
  w_jerk: 0.1
  w_terminal: 1.0
  # chosen: culling margin in units of the sigmoid width: cells and candidates farther than
  # range + cull_sigmas / gamma from every reachable pose contribute alpha < exp(-14) = 8e-7.
  # Since Lambda_0^FLC is |logit P(c=1)| (1.1 for an unseen cell, where dH/dLambda != 0) the tail
  # is first order in J: on three mission snapshots J changed by up to 4.9e-6 (H = 24) and 9.2e-6
  # (H = 60) relative at 10 sigmas, 3.3e-6 at 12, 1.3e-6 at 13, <= 3e-7 at 14 (limit 1e-6,
  # test_local_planner); 14 costs ~12 % more pairs than 10 at H = 60.
  cull_sigmas: 14.0
  # chosen: the anytime cut of a solve, in (step, cell) pair evaluations of J_info (nlp.py), not in
  # seconds, so a truncated solve stops at the same iterate on any machine and under any load (the
  # batch runner and the node graph fly the same mission).  8e5 = what 0.45 s buys: on hard_01 the
  # large solves cost 1.13 us per pair evaluation at load 4 on this 2-core machine, where the
  # median solve took 2.0x its idle time, i.e. ~0.57 us idle.  A cut solve still competes with
  # its warm-start candidates on J (planner.py).  0 = no work cut.
  work_budget: 800000
  # chosen: IPOPT wall-time safety net [s] against a starved or hung solver, not a schedule: the
  # work budget bounds a solve at ~0.5 s on a free core here, and at load 6 on this 2-core machine
  # solves reached 1.74 s, which a 1.5 s net cut (results then depend on the load).  3.0 s binds
  # only beyond a 6x slowdown; on a vehicle it costs at most one late plan (the 2.0 s horizon).
  max_wall_time: 3.0
  max_iter: 100
  tol: 1.0e-4

mcts:                       # MCTS baseline (Sec. VI; Tab. I action space), baselines/mcts.py
  # chosen: simulations per decision. 0.5 s buys ~590 simulations on one free core of the
  # reference machine (sims per CPU-second 1203 / 1169 over 200 decisions of hard_01 / medium_01,
  # depth 12; the wall-clock median was 214 / 210 while the machine ran three other jobs), so
  # sims = 600 is the paper-faithful budget, deterministic and machine-independent.  0 = stop on
  # the wall clock after time_budget_s instead (the paper's literal rule; machine-dependent).
  # The count stays 600 with the compiled search (issue 23 keeps it as the faithful setting: what
  # 0.5 s bought the numpy search, a prototype like the paper's), although 0.5 s of wall clock now
  # buys ~2400 simulations here (bench_mcts.py, paper_hard_01, load ~3): sims: 0 flies the literal
  # 0.5 s rule, a much stronger and machine-dependent MCTS.
  sims: 600
  sims_cheap: 120           # chosen: 1/5 of sims, for large sweeps (planner mcts_cheap)
  sims_deep: 2400           # chosen: 4x sims, what 0.5 s buys the compiled search here; issue 24's check whether more search removes the plateau (planner mcts_deep)
  time_budget_s: 0.5        # the paper: 0.5 s per decision (used when sims = 0)
  # chosen by a sweep at 80 simulations, seed 0, start pose 0, targets sampled at 400 s
  # (medium_01 / hard_01): this setting 162 / 119; depth 8: 205 / 104; info_weight 0.03: - / 100
  # (158 on medium_01 at 300 s vs 117); greedy-DLC rollout: 143 / 96 at 1.6x the cost per
  # simulation.  At 300 s on medium_01: info_weight 0 102, 0.3 115; depth 16 114; c_uct 0.5 147.
  # Single runs are noisy (+-20%); the base setting was best on the hard map, where the
  # horizon matters most, and deeper trees did not help.
  depth: 12                 # steps per simulation, tree + rollout (6 s, 3 m at v)
  discount: 0.95            # per-step discount of the simulated return
  # c_uct and info_weight tuned like every planner's open values (`himos tune`, tuning.yaml,
  # results/tuning/summary.md): the six tuning maps, start 0, 1000 s, 600 simulations, the compiled
  # sequential search, commit 5a7c73a.  Mean final ratio, d against c_uct 1.0 / info_weight 0.1:
  #   c_uct 1.0, info_weight 0.1:  0.589
  #   c_uct 0.5:                   0.632, +0.043 [-0.091, +0.177], 2/0/4
  #   info_weight 0.03:            0.520, -0.069 [-0.423, +0.286], 3/0/3
  #   both:                        0.635, +0.046 [-0.167, +0.259], 4/0/2  <- the highest mean (not significant)
  c_uct: 0.5                # UCB1 constant on min-max normalised child values
  info_weight: 0.03         # reward per nat of FLC information gain (expected targets per nat)
  fls_weight: 0.1           # FLS gain weight relative to FLC = w_sub / w_search of Tab. I
  rollout_forward: 0.5      # rollout surges straight on with this probability, else uniform random
  # chosen: 1 = sequential UCT, the faithful search (issue 23).  The compiled kernel makes it as cheap
  # as the numpy batch was not (bench_mcts.py), and the batch (virtual loss) is kept only if shown
  # not weaker over whole missions: 600 simulations, paper_tune_hard_01..03 x 4 starts, 2000 s,
  # batch 20 against 1 (mcts_fairness.yaml, results/mcts_fairness, commit 436c49f), 12 pairs,
  # d = batch 20 - batch 1, 95 % t CI, W/T/L; mean ratio batch 1 / batch 20:
  #   at 1000 s: -0.012 [-0.104, +0.080], 5/0/7; 0.640 / 0.627
  #   at 1500 s: -0.013 [-0.101, +0.076], 7/0/5; 0.766 / 0.753
  #   at 2000 s: +0.002 [-0.091, +0.094], 7/0/5; 0.817 / 0.819
  # The rule (mean d >= -0.01 and the CI's lower end above -0.02) is not met: the batch is not shown
  # not weaker (either search can stall on a depleted island for 500+ s), so sequential UCT it is,
  # for mcts, mcts_cheap and mcts_deep.  The earlier 400 s pairing (+0.013 [-0.012, +0.038] over
  # 12 pairs) ended before the first island was depleted.
  batch: 1
  heading_bins: 72          # 5 deg heading bins of the precomputed FLS/FLC tables

with_prior:                 # With Prior upper bound (Sec. VI), baselines/with_prior/
  time_limit_s: 100.0       # the paper: a generous 100 s for the offline OP (the compute limit when ortools_solution_limit is 0)
  ils_share: 0.5            # chosen: at most half of it for the ILS, the rest for OR-Tools GLS from its route (wall-clock mode)
  # chosen: ILS effort limits (deterministic), far above the online planner's.  Tuned like every
  # planner's open values (`himos tune`, tuning.yaml, results/tuning/summary.md): the six tuning
  # maps paper_tune_medium_01..03 and paper_tune_hard_01..03, start 0, 1000 s, commit 8d241ec.
  # Mean final ratio, paired difference against the file's values (95 % t CI, W/T/L):
  #   ils_grasp_starts 4, ils_share 0.5: 0.503
  #   ils_share 0.25:                    0.503, +0.000 [+0.000, +0.000], 0/6/0 (the split never binds)
  #   ils_grasp_starts 8:                0.522, +0.019 [-0.020, +0.058], 3/1/2   <- chosen (best mean; not significant)
  #   both:                              0.522, +0.019 [-0.020, +0.058], 3/1/2
  ils_grasp_starts: 8
  ils_max_iterations: 10000
  ils_patience: 2000
  ils_work_budget: 10000.0  # million cost-matrix entries (~20-50 s on a 50 m map)
  # chosen: counted work for OR-Tools' GLS (issue 23): its deterministic solution count instead of
  # the clock, so the route repeats on any machine and is cached (baselines/with_prior/cache.py).  On the
  # tuning maps (paper_tune_* x starts 0, 1, 2000 s; bench_with_prior_route.py, one search traced
  # to 1000 solutions, benchmarks/results/with_prior_route_tuning.json) the 100 s route's GLS got
  # 63-258 solutions at load 4-6 (<= ~360 on a free core) and beat the ILS route on 2 of 18 pairs
  # (at solutions 122 and 181); the counted search also did at 988.  Limit 200 matched the 100 s
  # route on all 18 pairs, 1000 beat it on one; 750 is the smallest candidate >= 2x the free-core
  # 100 s count, so the 100 s search is a prefix of the counted one.  Re-checked at route_c 2
  # (issue 35: D = 1000 m; 9 tuning maps x start 0, with_prior_route_tuning_c2.json): the 100 s
  # GLS got 155-685 solutions (load 1.6-4.7) and never beat the ILS route, every limit >= 100
  # matched it on 9 of 9, and the counted solve took 53-191 s.  0 = GLS until time_limit_s.
  ortools_solution_limit: 750
  safety_limit_s: 1000.0    # chosen: wall-clock net of the counted solve, ~6x its slowest tuning solve (~175 s niced at load 5)
  # Tuned (issue 35): the route's time-allocation factor.  D = T_total / route_c is the route's
  # length budget and T_local = route_c ||e_next|| each directive's.  The paper's c = 6 is HIMoS's
  # factor for a route re-planned at every arrival; solved once, offline, under 2000 / 6 = 333 m,
  # the route is 40 % of what the vehicle flies (823 m).  tuning_with_prior_route.yaml (6 tuning maps
  # x starts 0, 2, 2000 s, 72 runs at b13be8d; results/tuning_with_prior_route/summary.md), final
  # ratio, d vs 6, 95 % t, W/T/L:  6: 0.781 | 4: 0.870 +0.088 [-0.014, +0.191] 8/2/2 |
  # 3: 0.859 +0.078 [-0.012, +0.167] | 2.5: 0.868 +0.087 [-0.011, +0.185] | 2: 0.896 +0.115
  # [+0.028, +0.202] 9/0/3 (the one significant) | re-solve at 100 s ahead: 0.810 +0.028 [-0.024, +0.081].
  # Routes 333 / 500 / 590 / 590 / 590 m (below 3 all rewarding regions fit: the factor then sets
  # T_local), within FLS range of the path 0.815 -> 0.972.  with_prior_paper keeps 6.
  route_c: 2.0
  # Open (issue 35): re-solve the route on the true prior from the current pose with the time
  # left when it is exhausted or the vehicle is this many seconds ahead of its schedule; 0 = never.
  resolve_ahead_s: 0.0

himos_plus:                 # HIMoS+ (issue 36, beyond the paper; hierarchy.HimosPlus): what `himos_plus` flies
  # Tuned on the tuning maps (6 maps x 4 starts, 2000 s; d = candidate - himos, 95 % t interval).
  # Round 1, each alone (tuning_himos_plus.yaml, results/tuning_himos_plus, 144 runs at d241411):
  #   candidate                     | 1000 s                 | 2000 s                 | mission mean           | worst
  #   1 reward_mode unsampled       | +0.048 [+0.015, +0.081] | +0.021 [+0.005, +0.038] | +0.035 [+0.018, +0.051] | 0.897
  #   2 gp_prior_mode empirical     | +0.012 [-0.022, +0.047] | -0.000 [-0.025, +0.025] | +0.010 [-0.010, +0.030] | 0.846
  #   3 dynamics, timeouts kept     | +0.038 [+0.005, +0.071] | +0.019 [+0.003, +0.036] | +0.028 [+0.013, +0.044] | 0.928
  #   4 fixed horizon h = 8         | +0.013 [-0.023, +0.049] | +0.002 [-0.013, +0.018] | +0.011 [-0.009, +0.032] | 0.877
  #   5 all four (1-4)              | +0.080 [+0.043, +0.117] | -0.004 [-0.020, +0.011] | +0.050 [+0.034, +0.067] | 0.896
  # Round 2, combined (tuning_himos_plus_r2.yaml, results/tuning_himos_plus_r2, 48 runs at 0d49019):
  #   1 + 3                         | +0.050 [+0.009, +0.091] | +0.019 [+0.002, +0.035] | +0.042 [+0.026, +0.057] | 0.929
  #   1 + 3 + 4                     | +0.066 [+0.032, +0.099] | -0.010 [-0.027, +0.007] | +0.041 [+0.025, +0.056] | 0.900
  # Chosen: 1 + 3, the one combination that meets every goal of issue 36 (himos: worst 0.842).
  reward_mode: unsampled    # a sampled-out patch loses its pull (the demo collapse; paper_easy_03 start 3 at 0.500)
  gp_prior_mode: fixed      # empirical was level with himos at 1500 and 2000 s alone: not kept
  t_local_mode: dynamics    # issue 26's reach + dwell budget: faster early ...
  timeout_mode: keep        # ... and a timed-out region stays in the OP, scaled by what the DLC has not seen
  h_fixed: 0                # adaptive H = T_local / dt: h = 8 cost 0.029 at 2000 s on top of 1 + 3 (0 = adaptive)

fleet:                      # several vehicles over one belief (issue 38; himos_planning/fleet.py)
  # chosen: 3 m = 6 vehicle lengths of a 0.5 m/s AUV, one FLS range in half: two vehicles this close
  # look at the same sector, and at 0.5 m/s each has 3 s to turn away.
  d_sep: 3.0
  # chosen: a region on another vehicle's route beyond its v_next is worth half (it may re-plan before
  # it gets there); its v_next is taken outright (the visit will gather most of that region).
  route_discount: 0.5
