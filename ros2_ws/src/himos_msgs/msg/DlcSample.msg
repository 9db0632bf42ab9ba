# One update of the deterministic down-looking camera (HIMoS Sec. II-A, Eq. 2, scoring Eq. 4).

std_msgs/Header header          # stamp: time of the update; frame_id: map frame
geometry_msgs/Pose sensor_pose  # vehicle pose at the update, map frame
uint32[] cells                  # cells inside the 1 m x 1 m footprint (row-major from the origin cell)
uint8[] targets                 # c_j of each footprint cell (noise-free)
uint32 newly_sampled            # targets sampled for the first time at this update (history mask applied)
uint32 sampled_total            # targets sampled since the mission started
