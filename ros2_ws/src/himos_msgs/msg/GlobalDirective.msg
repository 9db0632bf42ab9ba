# Directive (v_next, T_local) of the global planner to the local planner (HIMoS Sec. IV-C).

uint8 LEVEL_MACRO = 0   # 4 m macro region
uint8 LEVEL_MICRO = 1   # 2 m micro region

std_msgs/Header header              # stamp: time the directive was computed; frame_id: map frame
bool exhausted                      # true: no reward left anywhere (every node visited or zero); v_next is unset
geometry_msgs/Point v_next          # centroid of the next target region, map frame [m] (z = 0)
int32 v_next_id                     # id of that region in the planner's graph
uint8 v_next_level                  # LEVEL_MACRO or LEVEL_MICRO
float64 v_next_half_size            # half the side of that region [m]
float64 reach_radius                # HasReached: within this distance of v_next [m]
bool over_budget                    # v_next lies beyond D_rem (the nearest rewarding region)
float64 t_local                     # local time budget T_local = c * ||e_next|| [s]
geometry_msgs/Point[] route         # remaining OP route after v_next (for display), map frame [m]
int32[] route_ids                   # region ids of route
GlobalSolveStats stats
