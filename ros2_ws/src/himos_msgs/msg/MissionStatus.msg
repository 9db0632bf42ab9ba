# Progress of a search-and-sample mission (HIMoS Sec. II-C, Eq. 4).

uint8 STATE_RUNNING = 0
uint8 STATE_FINISHED = 1   # time budget spent
uint8 STATE_FAILED = 2     # a node died or the mission was aborted; see message
uint8 STATE_STOPPED = 3    # stopped before the budget was spent, on request (a stop signal, a cancelled goal); see message

std_msgs/Header header
uint8 state
float64 elapsed            # mission time since start [s]
float64 budget             # T_total [s]
uint32 sampled             # targets sampled by the DLC so far (each counted once)
uint32 total_targets       # targets in the ground-truth map
float64 confirmation_ratio # sampled / total_targets, in [0, 1]
uint32 late_plans          # realtime: steps executed without the command planned for them
uint32 stopped_steps       # realtime: late steps on which the vehicle stopped, its last command being older than vehicle.cmd_timeout
uint32 resent_updates      # lockstep: updates published again because a node had not answered
string message             # human-readable detail, empty when nothing to report
