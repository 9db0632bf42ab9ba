# One receding-horizon solve of the local planner (HIMoS Sec. V-E).

uint8 STATUS_SOLVED = 0             # IPOPT converged
uint8 STATUS_FALLBACK_SHIFTED = 1   # IPOPT failed or timed out: shifted previous plan used
uint8 STATUS_FALLBACK_STRAIGHT = 2  # IPOPT failed or timed out: straight line towards v_next used
uint8 STATUS_ACCEPTABLE = 3         # IPOPT stopped early (acceptable level, iteration or time cap), plan kept
uint8 STATUS_FALLBACK_TOUR = 4      # IPOPT failed or timed out: greedy candidate-tour warm start used

std_msgs/Header header          # stamp: time of the planning cycle; frame_id: map frame
float64 dt                      # step of the plan [s] (0.5)
# Planned states x_0..x_H in the map frame: position [m], heading [rad].
float64[] x
float64[] y
float64[] yaw
# Controls u_0..u_{H-1}, body frame: surge v_x [m/s], sway v_y [m/s], yaw rate omega [rad/s].
float64[] v_x
float64[] v_y
float64[] omega
uint32 n_exec                   # steps of this plan that will be executed (N_exec = 4)
uint8 status                    # STATUS_*
string solver_status            # IPOPT's return status, verbatim
float64 solve_time              # wall time of the solve [s]
uint32 iterations               # IPOPT iterations
float64 cost                    # J = J_scout + J_samp + J_reg of the executed plan
bool degraded                   # realtime: cut short by its deadline (fewer iterations, or the best warm start)
