# Parameters for running the South Harbour scenario node by node (`ros2 run`), in real
# time, in any order: use it after config/ship_gnc.yaml, e.g.
#   ros2 run ship_plant plant_node --ros-args --params-file config/ship_gnc.yaml \
#       --params-file config/south_harbour_by_hand.yaml
# The start pose repeats the scenario's (config/scenarios/south_harbour.yaml), in ROS yaw.
plant:
  ros__parameters:
    clock_mode: realtime
    real_time_factor: 50.0           # 50 sim seconds per wall second: about 85 s to dock (4200 s sim)
    command_max_age_s: 5.0           # sim seconds: a few ms of wall latency at this factor
    start_pose:
      x_east_m: 150.0
      y_north_m: -2200.0
      yaw_enu_deg: 100.0             # nautical 350 deg
guidance:
  ros__parameters:
    scenario: south_harbour
navigation:
  ros__parameters:
    reference:
      match: latest                  # real time: use the newest reference, not the same stamp
