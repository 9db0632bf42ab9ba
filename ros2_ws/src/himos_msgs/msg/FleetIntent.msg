# What one vehicle of a fleet intends, after its step at header.stamp (issue 38): the input the
# other vehicles' planners need for sequential allocation (himos_planning/fleet.py) and for the
# separation constraint, sent on /himos/fleet/intent once per step before the vehicle's command.
std_msgs/Header header          # stamp: mission time of the step; frame_id: map frame
uint32 vehicle                  # index in the fleet (0 plans first at every step)
bool has_directive              # false: no directive yet (or the vehicle is lost)
bool exhausted                  # the directive says no reward is left
int32 v_next_id                 # region the vehicle is heading for (taken at factor 0)
int32[] route_ids               # the rest of its OP route (taken at fleet.route_discount)
bool has_plan                   # false: no local plan yet (the others predict its pose held)
float64 plan_t                  # mission time of its latest local plan [s]
float64[] plan_x                # that plan's states x_0..x_H, map frame [m]
float64[] plan_y
# Regions the vehicle marked visited during this step (reached, or given up after T_local), in
# order, with its position then: the fleet's visited set is one list, in the batch runner's order.
int32[] new_visit_ids
geometry_msgs/Point[] new_visit_positions
