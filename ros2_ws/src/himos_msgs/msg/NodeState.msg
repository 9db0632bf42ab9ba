# One node's part in the mission graph's start-up handshake and lockstep bookkeeping
# (himos_core/ros/lockstep.py).  Published on /himos/graph/state.

uint8 STATE_STARTING = 0   # endpoints created; announced until the mission's first update arrives
uint8 STATE_RUNNING = 1    # the mission runs; header.stamp = the last update this node has answered

std_msgs/Header header     # RUNNING: mission time of the last update answered
string node                # node name
uint8 state                # STATE_*
string[] subscribes        # topics (and services served) this node needs to receive
string[] publishes         # topics (and services called) this node sends on
uint32[] matched           # per entry of publishes: readers matched on the writer's side (a called service: 1 if ready)
string detail              # what the node is doing, e.g. "planning t = 12.5 s"; empty when idle
