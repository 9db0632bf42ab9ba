# Statistics of one global-planner call (HIMoS Alg. 1).
float64 solve_time      # wall time of the whole call [s]
float64 gp_time         # wall time of TrainGP + reward evaluation [s]
float64 op_time         # wall time of SolveOP (GRASP + iterated local search) [s]
uint32 n_nodes          # |V_opt|
uint32 n_macro          # |V_macro|
uint32 n_micro          # |V_micro|
uint32 n_visited        # |V_visit|
float64 d_rem           # distance budget D_rem = T_rem / c [m]
float64 route_reward    # sum of r_i along the returned route
float64 route_length    # length of the returned open path [m]
uint32 iterations       # local-search iterations performed
