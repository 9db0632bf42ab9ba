# Full-precision belief of the vehicle (HIMoS Sec. II-B) for the planners.
# The OccupancyGrid topics carry the same layers rounded to 0..100 for display.

std_msgs/Header header          # stamp: time of the last fused observation; frame_id: map frame
nav_msgs/MapMetaData info       # width, height, resolution [m/cell], origin (lower-left corner)
# Row-major from the origin cell, length width * height.
float32[] substrate_logodds     # l^S, saturated to [l_min, l_max]
float32[] coral_logodds         # l^C (conditional on hard substrate), saturated to [l_min, l_max]
uint8[] dlc_covered             # history mask xi: 1 where the DLC has already looked
