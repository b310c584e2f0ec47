"""Topic names of the ship-gnc graph, relative so a namespace can hold a second ship.

docs/interfaces.md is the contract; these constants are its one copy in code.
"""

CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"

SHIP_POSE = "ship/pose"  # geometry_msgs/PoseStamped, map (ENU), measured
SHIP_TWIST = "ship/twist"  # geometry_msgs/TwistStamped, base_link (FLU), measured
SHIP_THRUST = "ship/thrust"  # geometry_msgs/WrenchStamped, base_link (FLU), actual thruster force
SHIP_GROUND_TRUTH = "ship/ground_truth"  # nav_msgs/Odometry, map -> base_link, noise-free
SHIP_THRUST_CMD = "ship/thrust_cmd"  # geometry_msgs/WrenchStamped, base_link (FLU), commanded

STATE_QOS_DEPTH = 10  # reliable, keep-last, volatile
