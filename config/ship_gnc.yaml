# Default parameters of every ship-gnc node (Nav2 style: one file, keyed by node name).
# Every tunable of the stack has its one default here; nodes declare exactly these keys and
# refuse to start on an unknown key.  Units are in the names.  Conventions:
#   map frame ENU (x east, y north), base_link FLU; yaw_enu_deg is ROS yaw (CCW from east).
#   Directions of current and wind are nautical: degrees clockwise from north.
plant:
  ros__parameters:
    vessel: ropax_ferry              # a name in config/vessels/ or a path to a vessel YAML
    clock_mode: lockstep             # lockstep (deterministic, as fast as possible) | realtime
    step_period_s: 10.0              # control period: one state message and one command per step
    integration_dt_s: 0.1            # RK4 step (s)
    real_time_factor: 1.0            # realtime mode: sim seconds per wall second
    lockstep_wait_timeout_s: 2.0     # lockstep: wall seconds to wait for the step's command
    lockstep_republish_period_s: 0.25  # lockstep: re-send an unanswered step's measurement (wall s)
    lockstep_wait_for_commander: true  # lockstep: start stepping once a command publisher exists
    command_timeout_s: 30.0          # sim seconds without a valid command -> zero thrust
    command_max_age_s: 1.0           # realtime: a command older than this (sim s) is stale
    diagnostics_period_s: 1.0        # wall seconds between /diagnostics messages
    log_throttle_s: 5.0              # wall seconds between repeated warnings
    map_frame: map
    base_frame: base_link
    seed: 0                          # seeds the current variation and the measurement noise
    start_pose:
      x_east_m: 0.0
      y_north_m: 0.0
      yaw_enu_deg: 90.0              # ROS yaw: 90 = bow pointing north
    model:
      coriolis: true                 # C_RB(nu) and C_A(nu_r) (thesis 2.28)
      quadratic_damping: true
      thruster_rate_limit: false     # limit d(tau)/dt to the vessel's max_rate
    current:
      speed_mps: 0.0
      set_toward_deg: 0.0            # direction the current flows toward
      variation_sigma_mps: 0.0       # std of a Gauss-Markov speed variation (0: constant)
      variation_time_constant_s: 600.0
    wind:
      speed_mps: 0.0
      from_deg: 0.0                  # direction the wind blows from
      air_density_kg_m3: 1.226
    bias:                            # the thesis's constant bias b in R(psi)^T b (2.30), NED
      force_north_n: 0.0
      force_east_n: 0.0
      moment_down_nm: 0.0
    noise:
      enabled: false
      position_sigma_m: 0.5
      heading_sigma_deg: 0.5
      velocity_sigma_mps: 0.05
      yaw_rate_sigma_degps: 0.05
