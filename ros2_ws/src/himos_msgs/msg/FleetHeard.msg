# What one vehicle of a fleet has heard over the acoustic link by the step at header.stamp
# (issue 38, fleet mode ``channel``): each other vehicle's intent as last received - where it was,
# what it was heading for, when that intent was sent (himos_sim/runner/fleet_link.py KnownIntent).
# Published by himos_channel under the receiver's namespace; the receiver's local planner allocates
# around these directives and keeps d_sep from these held positions, widened by their age.
std_msgs/Header header          # stamp: mission time of the step; frame_id: map frame
uint32 receiver                 # index in the fleet of the vehicle that heard all this
# One entry per other vehicle (parallel arrays, in vehicle order).  Before anything is heard, the
# entry is the vehicle's start: exhausted, v_next_id -1, no route, its start position, sent_t 0.
uint32[] vehicle                # the other vehicle's index
float64[] sent_t                # mission time the intent was sent [s]
bool[] exhausted                # its directive said no reward is left (it takes nothing)
int32[] v_next_id               # region it is heading for (taken at factor 0)
float64[] x                     # its position when it sent the intent, map frame [m]
float64[] y
uint32[] route_len              # how many of route_ids are this vehicle's (as much as a frame held)
int32[] route_ids               # the routes, flattened in the order of ``vehicle``
