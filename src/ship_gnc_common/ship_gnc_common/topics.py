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

STATE_QOS_DEPTH = 100  # reliable, keep-last, volatile: room for a recorder that lags a burst

GUIDANCE_REFERENCE = "guidance/reference"  # geometry_msgs/PoseStamped, map, stamped t_k
GUIDANCE_ROUTE = "guidance/route"  # nav_msgs/Path, map, transient local
GUIDANCE_MARKERS = "guidance/markers"  # visualization_msgs/MarkerArray, map, transient local
GUIDANCE_MISSION_STATE = "guidance/mission_state"  # diagnostic_msgs/DiagnosticArray, transient local,
# stamped with the sim time the state was reached (TEAM contract 3)
GUIDANCE_SPEED_LIMIT = "guidance/speed_limit"  # geometry_msgs/TwistStamped, base_link, stamped t_k:
# linear.x / linear.y = largest allowed |surge| / |sway| (m/s) ahead (TEAM contract 4)

GUIDANCE_RUN_FILES = "guidance/run_files"  # std_msgs/String, transient local: the scenario, map and vessel
# files the route was planned with, one YAML text (ship_gnc_common/run_files.py), so a bag holds its inputs

GUIDANCE_CORRIDOR = "guidance/corridor"  # geometry_msgs/PolygonStamped, map, stamped t_k: convex free
# water around the ship and its route ahead (TEAM contract 5)

GUIDANCE_REFERENCE_PATH = "guidance/reference_path"  # nav_msgs/Path, map, stamped t_k: the intended poses
# over the MPC's horizon, each stamped with its own time t_k + j Ts (contract 8)

NAVIGATION_STATE = "navigation/state"  # std_msgs/Float64MultiArray, layout in nav_state.py
NAVIGATION_ODOM = "navigation/odom"  # nav_msgs/Odometry, map -> base_link, estimate

MPC_PREDICTED_PATH = "mpc/predicted_path"  # nav_msgs/Path, map, stamped t_k; pose j stamped t_k + (j + 1) Ts
MPC_THRUST_NEED = "mpc/thrust_need"  # geometry_msgs/WrenchStamped, base_link at the berth heading (FLU),
# stamped t_k: thrust needed to hold the berth under the present disturbance (TEAM contract 6)

# the topics a node of the graph decides on (its per-step inputs), with their types: a run
# names every foreign publisher on them that a scan lists (the mission state, /diagnostics,
# the ground truth and /clock are watched besides)
DECISION_INPUTS = (
    (SHIP_POSE, "geometry_msgs/msg/PoseStamped"), (SHIP_TWIST, "geometry_msgs/msg/TwistStamped"),
    (SHIP_THRUST, "geometry_msgs/msg/WrenchStamped"), (SHIP_THRUST_CMD, "geometry_msgs/msg/WrenchStamped"),
    (GUIDANCE_REFERENCE, "geometry_msgs/msg/PoseStamped"), (GUIDANCE_REFERENCE_PATH, "nav_msgs/msg/Path"),
    (GUIDANCE_CORRIDOR, "geometry_msgs/msg/PolygonStamped"), (GUIDANCE_SPEED_LIMIT, "geometry_msgs/msg/TwistStamped"),
    (NAVIGATION_STATE, "std_msgs/msg/Float64MultiArray"), (MPC_THRUST_NEED, "geometry_msgs/msg/WrenchStamped"),
)
# of those, the ones on which one message acts at once (an abort; a command the plant applies):
# ``ship-gnc run`` also counts every publisher that ever matched them, so one that published
# once and left before a scan listed it is named too (one /mpc/thrust_need of 3x the limit,
# sent by the input fuzzer, aborted the mission).  A subscription per topic costs the run's
# probe a callback per message: watching all ten (a lockstep plant at ~100 steps/s), one
# loaded suite run timed out waiting for the first step (not reproduced alone); these two are
# one message per step each
ONE_MESSAGE_INPUTS = tuple((t, k) for t, k in DECISION_INPUTS if t in (SHIP_THRUST_CMD, MPC_THRUST_NEED))
