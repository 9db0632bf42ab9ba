# One update of a probabilistic scouting sensor (HIMoS Sec. II-A, Eq. 1).
# Every cell inside the sensor's sector FOV receives exactly one binary outcome per update.

uint8 SENSOR_FLS = 0   # forward-looking sonar: observes substrate s (1 hard, 0 sand)
uint8 SENSOR_FLC = 1   # forward-looking camera: observes coral target c

std_msgs/Header header          # stamp: time of the update (sim time in lockstep mode); frame_id: map frame
uint8 sensor                    # SENSOR_FLS or SENSOR_FLC
geometry_msgs/Pose sensor_pose  # vehicle pose at the update, map frame [m, quaternion about +z]

# Observed cells. Index = row * width + col, row 0 at the map origin (south edge), as in
# nav_msgs/OccupancyGrid; width comes from the map (see BeliefState.info).
uint32[] cells
uint8[] outcomes                # z in {0, 1}, one per cell
float32[] distances             # robot-to-cell-centre distance d [m], one per cell
