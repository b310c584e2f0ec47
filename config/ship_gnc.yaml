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
                                     # (time the plant itself was held up by load not counted)
    lockstep_republish_period_s: 0.25  # lockstep: re-send an unanswered step's measurement (wall s)
    lockstep_wait_for_commander: true  # lockstep: start stepping once a command publisher exists
    lockstep_wait_for_subscribers: ""  # lockstep: also wait for subscribers on these topics, as
                                       # "topic[:count]" comma-separated, e.g. "ship/ground_truth:2"
                                       # (a measurement topic or clock)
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

navigation:
  ros__parameters:
    use_sim_time: true
    vessel: ropax_ferry              # for the estimator's model
    map_frame: map
    base_frame: base_link
    diagnostics_period_s: 1.0
    log_throttle_s: 5.0
    stamp_future_tolerance_s: 10.0   # an input stamped later than this past the node's clock is rejected (>= plant step_period_s)
    reference:
      mode: topic                    # topic: guidance/reference | fixed: the pose below
      match: exact                   # exact: wait for the reference stamped t_k (lockstep) | latest
      x_east_m: 0.0                  # fixed mode: reference pose in map (ENU), ROS yaw
      y_north_m: 0.0
      yaw_enu_deg: 90.0
    estimator:
      enabled: true                  # on: the EKF's pose and velocity, and its current and bias for the MPC's
                                     # thrust need at the berth (issue 17); off: measurements pass straight
                                     # through (the thesis's raw mode, 3.1: a scenario's navigation override)
      integration_dt_s: 1.0          # prediction sub-step
      position_sigma_m: 0.5          # measurement noise assumed by the filter
      heading_sigma_deg: 0.5
      velocity_sigma_mps: 0.05
      yaw_rate_sigma_degps: 0.05
      acceleration_sigma_mps2: 0.0005  # process noise (white acceleration) on u, v
      yaw_acceleration_sigma_degps2: 0.0005
      bias_force_sigma_n_per_sqrt_s: 2.0e3     # random walk of the earth-fixed bias b (estimate, below)
      bias_moment_sigma_nm_per_sqrt_s: 2.0e6   # the yaw moment of a 20 m/s wind on the ferry (Fossen's model,
                                               # vessel file: q c_n A_L L ~ 2e7 N m, 45 deg off the bow) flips
                                               # sign in a 90 deg turn of ~300 s: 4e7/sqrt(300) ~ 2e6 N m/sqrt(s)
                                               # (estimate); at 2e4 the heading estimate
                                               # lagged 2.3 deg in such a turn and the hull touched the quay
                                               # (study south_harbour_wind). The force's walk stays well
                                               # under that rate (5e4 N/sqrt(s)) so that a constant bias and a
                                               # current stay apart (src/ship_navigation/test/test_navigation_pure.py)
      initial_bias_sigma_n: 1.0e6
      initial_bias_moment_sigma_nm: 1.0e8
      current_sigma_mps_per_sqrt_s: 0.0002     # random walk of the earth-fixed current c (estimate: 0.006 m/s drift in 15 min)
      initial_current_sigma_mps: 1.0           # initial std of the current (harbour currents stay below ~1.5 m/s)
      model_damping_scale: 1.0       # model mismatch: the filter's damping D, d = this x the vessel file's [0.25, 4]
      model_added_mass_scale: 1.0    # model mismatch: the filter's added mass M_A = this x the vessel file's [0.25, 4]
      innovation_gate_sigma: 100.0   # a measurement this many sigmas (Mahalanobis, P + R) off the prediction is
                                     # not fused, the step answered with the prediction [3, 1e6]; the largest
                                     # fused in calm, noisy, disturbed and mismatched runs: docs/safety.md section 8
      gate_restart_steps: 3          # after this many gated in a row the filter starts again from the
                                     # measurement (a real jump, or a filter gone wrong, never locks it out)

mpc:
  ros__parameters:
    use_sim_time: true
    vessel: ropax_ferry
    formulation: integral_action     # integral_action (thesis 4.3, model 2.37) | plain (thesis 4.2, 2.36)
    sample_time_s: 10.0              # Ts; must equal the plant's step_period_s
    prediction: turning              # turning (the default): positions rotated with the planned headings and
                                     # velocities (Coriolis, quadratic damping) linearised along the last plan
                                     # (ship_mpc/rti_model.py, docs/mpc.md: the plan is the motion flown,
                                     # issue 17; costs ~10-20x a parallel step) | parallel: the thesis's
                                     # vessel-parallel LTI model (a preset: make experiments)
    reference_mode: trajectory       # trajectory (the default): track guidance/reference_path (poses at
                                     # t_k + j Ts) | setpoint: the one reference pose of navigation/state
                                     # (the thesis, a preset: make experiments)
    rti:                             # turning: real-time iterations (ship_mpc/rti_model.py, docs/mpc.md)
      max_iterations: 3              # QPs per step at most: after a solve whose plan leaves the guide it was
      heading_tolerance_deg: 1.0     # linearised about by more than this in heading or this in surge or sway,
      speed_tolerance_mps: 0.05      # the model is re-linearised about that plan and the QP solved again
    model_damping_scale: 1.0         # model mismatch: the MPC model's damping D, d = this x the vessel file's [0.25, 4]
    model_added_mass_scale: 1.0      # model mismatch: the MPC model's added mass M_A = this x the vessel file's [0.25, 4]
    horizon_steps: 20                # N
    min_horizon_s: 40.0              # N is raised to cover at least this (braking under rate bounds)
    terminal_cost: riccati           # riccati (DARE) | weight; the thesis and plain presets use their own
    weights_preset: scaled           # scaled (below) | thesis (raw SI, thesis 4.3/appendix A)
    solver: daqp                     # daqp (exact active set, default) | osqp
    input_rate_max_per_s: [2.0e5, 5.0e4, 2.0e7]   # hard bound on d(u)/dt: N/s, N/s, N*m/s
    max_consecutive_failures: 3      # then zero thrust
    state_max_age_s: 30.0            # a state older than this (vs /clock) is stale
    map_frame: map
    base_frame: base_link
    diagnostics_period_s: 1.0
    log_throttle_s: 5.0
    stamp_future_tolerance_s: 10.0   # an input stamped later than this past the node's clock is rejected (>= plant step_period_s)
    guidance_discovery_wait_s: 10.0  # lockstep, trajectory: the first state waits up to this long (wall s) for
                                     # guidance's reference path while DDS discovery finds guidance (0.1-2 s,
                                     # more under load): answered without it, the first command was the
                                     # set-point's and the graph's run was no longer the direct run's; a graph
                                     # without guidance starts after this
    busy_poll_s: 0.0                 # after each command, poll for the next state this long instead
                                     # of sleeping (keeps the core awake: lower step time, one core busy;
                                     # pair it with executor_cpu_core, see README "Low latency")
    executor_cpu_core: -1            # the core the control thread owns (its middleware threads move
                                     # off it); -1: no pinning
    scaled:                          # each weight multiplies a squared, normalised quantity
      position_per_m: 1.0            # (position error / 1 m)^2
      heading_per_deg: 1.0           # (heading error / 1 deg)^2
      speed_per_mps: 100.0           # (speed / 1 m/s)^2, speed from d_eta / Ts
      yaw_rate_per_degps: 100.0      # (yaw rate / 1 deg/s)^2
      thrust_change_per_bound: 0.01  # (d_tau / thrust bound)^2
      input_rate_per_bound: 100.0    # (du / (input_rate_max * Ts))^2: sets the gain, hence noise
      slack_quadratic: 1.0e8         # eps^2, eps = bound violation as a share of the bound
      slack_linear: 1.0e9            # eps: exact penalty, above the largest l1 norm of the thrust rows'
                                     # multipliers measured over bench/mpc_step.py's runs (2.2e7 in
                                     # these units); a step where it is not is detected and re-solved
    constraints:                     # rows inside the QP (integral action only), each group soft
      speed:                         #   with its own slack and an exact-penalty linear weight
        enabled: true                # |surge|, |sway| <= guidance/speed_limit over the horizon
        slack_quadratic_per_mps2: 1.0e4
        slack_linear_per_mps: 1.0e6
      obstacle:
        enabled: true                # hull corners inside guidance/corridor over the horizon
        rows_per_step: 4             # corridor edges kept per predicted step (the nearest ones)
        margin_m: 1.0                # hull corners keep this far inside the corridor at rest (m) ...
        margin_per_mps: 5.0          # ... plus this per m/s of the planned speed (m per m/s) ...
        margin_max_m: 8.0            # ... up to this (m)
        horizon_steps: 0             # predicted steps with rows (0: all N)
        slack_quadratic_per_m2: 1.0e3
        slack_linear_per_m: 1.0e3      # starts low: the exact penalty is kept by the per-step check (a slack
                                     # on a feasible problem raises it past the multipliers, controller.py);
                                     # at 1.0e6 an unavoidable violation read from a noisy pose swung the
                                     # ferry's heading 9 deg and put the stern on the quay (noise seed 8)
      match: exact                   # exact: a state waits for the corridor and speed limit of its step
                                     # once they have come (lockstep) | latest: take what is there
      corridor_max_age_s: 30.0       # a corridor or speed limit older than the state by more (sim s)
                                     # is stale: counted, and the step falls back (see mpc_step)
      # a corridor is the ship's (ship_mpc/corridor_check.py) while no hull corner stands further
      # outside it than corridor_hull_tolerance_m + corridor_hull_tolerance_beams x beam (m); else
      # it is refused (corridor_off_hull). Estimate (docs/safety.md): guidance builds the corridor
      # around the hull of the same step, so a real one holds it; bench/corridor_tolerance.py
      # measured the worst corner outside at <= 0 m in calm, noisy and rough runs. Headroom for
      # a soft step: margin_max_m (8 m, the depth the rows hold corners in) + 2 m of measurement
      # noise (4 sigma of 0.5 m) = 10 m, plus one beam for the corner swing of a 5 deg heading
      # error over half a hull (0.087 x 90 m = 8 m on the ferry, < its 28 m beam)
      corridor_hull_tolerance_m: 10.0
      corridor_hull_tolerance_beams: 1.0
    increment_observer:              # the velocity form's increments dx, filtered with the model
      pose_gain: 0.1                 # (ship_mpc/increment_observer.py): 1 = measured increments (thesis);
      velocity_gain: 0.1             # lower rejects measurement noise (bench/safe_control.py: 0.1 docks
      thrust_gain: 1.0               # every noise seed without the estimator, 1.0 none); thrust feedback is
                                     # noise-free. Its price on noise-free states: lag in hard turns (calm
                                     # generated harbours: least underway clearance 5.1 m, 8.0 m last stop)
    thrust_need:                     # mpc/thrust_need: thrust to hold the berth against the disturbance
      model: force                   # force: an earth-fixed disturbance force | current: an equivalent
                                     # current (see ship_mpc/thrust_authority.py for when each is right)
      filter_time_constant_s: 120.0  # first-order low-pass of the estimate (s)
      steady_yaw_rate_degps: 0.05    # the estimate is updated only on steps turning slower than this
      steady_accel_mps2: 0.002       # ... and accelerating less than this (surge and sway)
      min_samples: 10                # steady steps before a need is published
      saturated_s: 120.0             # a DOF at its thrust limit this long needs at least the limit (s; 0: off)
      saturated_moving_mps: 0.05     # ... unless it moves the ship its way faster than this (surge, sway): a
      saturated_turning_degps: 0.05  # manoeuvre, not the sea winning (yaw: this rate). Estimate: 1 sigma of
                                     # plant.noise's velocity and yaw rate; raw noise can only reset the count
                                     # (the rule fires later), never start it while the ship wins ground
      saturated_max_speed_mps: 1.0   # ... and only while slower than this over ground: under way a DOF at
                                     # its limit holds the track at that heading (no crab angle); turned into
                                     # the berth's axes it read a wind abeam of the route as 100 % of surge at
                                     # a berth needing 29 % (generated harbour 354, current 0.5 + wind 15 m/s)
      saturated_max_heading_offset_deg: 20.0  # ... and only while its axes lie within this of the
                                     # berth's (either way round): a limit held across them, turning onto a
                                     # wall berth in a 20 m/s wind, read as 100 % at berths needing 23-66 %
    thesis:                          # thesis (4.2) and appendix A, raw SI units, y = all 9 states
      q_terminal: [1.0, 1.0, 1.0e10, 0.0, 0.0, 0.0, 1.0e8, 1.0e8, 1.0e8]   # Q_f2
      stage_factor: 0.05             # Q1 = 0.05 Q_f
      q_input_rate: [1.0, 1.0, 1.0]  # Q2 = I
      slack: 1.0e10                  # S
    plain:                           # thesis 4.2 (4.1): Q1 on [eta, nu], no input or terminal weight
      q_state: [1.0e6, 1.0e6, 1.0e6, 1.0, 1.0, 1.0]
      q_input: [0.0, 0.0, 0.0]
    osqp:
      eps_abs: 1.0e-7               # at 1e-6 the first move was off by 2 % of the rate bound
      eps_rel: 1.0e-7
      polish: true
      max_iter: 20000
      adaptive_rho_interval: 0       # iterations between rho updates (0: OSQP's automatic choice)
    daqp:
      iter_limit: 2000
      primal_tol: 1.0e-9

guidance:
  ros__parameters:
    use_sim_time: true
    scenario: south_harbour          # a name in config/scenarios or a path to a scenario YAML
    map_sha256: ""                   # the map's digest (HarbourMap.digest) as the run checked it: guidance refuses
                                     # to start on a map that differs (ship-gnc run and the launch set it; "": unchecked)
    map_frame: map
    diagnostics_period_s: 1.0
    log_throttle_s: 5.0
    stamp_future_tolerance_s: 10.0   # an input stamped later than this past the node's clock is rejected (>= plant step_period_s)
    safety_margin_m: 12.0            # route clearance = half beam + this
    berth_margin_m: 4.0              # at start, berth and on the approach leg: half beam + this
    sample_spacing_m: 10.0           # boundary sampling for the Voronoi diagram
    frame_padding_m: 1000.0          # bounding frame around the scene (only bounds the diagram)
    clearance_penalty: 1.0           # edge cost = length * (1 + penalty * required / clearance)
    connect_neighbours: 12           # Voronoi vertices tried when linking start and approach
    approach_distance_m: 360.0       # approach leg along the berth heading, checked with the berth margin
                                     # (2 ferry lengths; 0: none); a berth's approach_length_m overrides it
    approach: ahead                  # ahead | astern (the last leg stern first; the approach point then
                                     # lies ahead of the berth); a berth's own approach overrides it
    entry_extension_ship_lengths: 4.0  # the berth line is extended this far behind the approach point
                                     # (steps of half a ship length) for entry points needing no turn
    turning_candidates: 4            # open-water turning points tried when no direct route fits the hull
    planning_time_budget_s: 5.0      # route planning refuses (naming this) when it takes longer (CPU s of the planner)
    planning_simplify_above_vertices: 20000  # land of more vertices is planned on a conservative outline:
    planning_simplify_m: 1.0         # Douglas-Peucker at this tolerance, grown by it (contains the land, grows
                                     # it by 2-3x this; at most a quarter of the smaller margin). The judge and
                                     # guidance keep the land as loaded (docs/safety.md, a large valid island)
    band_above_samples: 8000         # large maps (more boundary samples than this; config/ maps have 2500-7200, a
                                     # 20 km fjord ~10600): a coarse route first, the fine graph only in a band
                                     # around it, the whole map when the band holds no route (0: never)
    band_half_width_m: 1000.0        # the band: the coarse route grown by this on each side (room for the
                                     # alternatives the search tries: turning points, wide water)
    band_coarse_spacing_m: 50.0      # boundary sampling of the coarse route (5 x sample_spacing_m)
    thin_waypoints: true
    thin_keep_clearance_share: 0.75  # a thinned leg keeps this share of the skipped path's hull clearance
    thin_clearance_cap_m: 40.0       # ... up to safety margin + this (open water corners may be cut)
    yaw_mode: tangent                # tangent (path) | bound (slope of the nearest bound, thesis)
    reference_mode: lookahead        # waypoint: the active waypoint itself (thesis) | lookahead:
    lookahead_m: 80.0                #   a point this far ahead on the leg, the waypoint at its end
    reference_lead_s: 30.0           # lookahead: the carrot is min(lookahead_m, speed limit * this) ahead;
                                     # measured: the MPC closes an error e at ~e / 33 s (80 m -> 2.4 m/s);
                                     # 30 s keeps the ship ~10 % under the limit
    trajectory:                      # guidance/reference_path: the intended poses over the MPC's horizon
      step_s: 10.0                   # spacing in time (s): the MPC's Ts
      horizon_s: 200.0               # time covered after t_k (s): at least the MPC's N Ts
      acceleration_mps2: 0.01        # largest gain of speed along the route (m/s^2), from the ship's speed.
                                     # Estimate: 7 % of the ferry's full-ahead 4 MN over its mass with surge
                                     # added mass (2.8e7 kg: 0.14 m/s^2), so the plan never outruns the ship
      turn_in_place_deg: 45.0        # a waypoint turning the heading more than this (the approach point) is
                                     # reached at rest (braked at acceleration_mps2) and turned in place
      turn_rate_degps: 0.75          # ... at this yaw rate. Estimate: the ferry turned 90 deg on the spot at the
                                     # South Harbour approach point in ~120 s under the set-point MPC (0.75 deg/s)
    time_limit_factor: 2.0           # no limits.time_s in the scenario: limit = factor * (schedule time + hold).
                                     # Estimate: the schedule leaves out turns and speeding up; 229 docked
                                     # generated-harbour runs (calm, current, noise, wind) took 1.32x it
                                     # (median), 1.43x (p90), up to the old 1.5 where 6 more ended 6-11 m
                                     # from their berths on the time limit
    speed:                           # the speed schedule along the route (guidance/speed_limit)
      cruise_mps: 2.5                # open water (the ferry's cruise so far: 2.4 m/s)
      near_berth_mps: 0.9            # within near_berth_ship_lengths of the berth, along the route: below
                                     # the 1 m/s above which the hull must keep 5 m from land (issue 9),
                                     # with room for the speed rows' overshoot; at 1.0 a calm generated
                                     # harbour passed its pier at 1.0007 m/s 5.1 m off on the approach
      near_berth_ship_lengths: 3.0
      final_mps: 0.3                 # in the last final_distance_m
      final_distance_m: 50.0
      arrival_mps: 0.12              # at the berth: 0.03 below the berthing limit (~0.15 m/s, fender design
                                     # practice), the margin for measurement noise: aiming at 0.15, 3 of 18
                                     # noise runs arrived at 0.153-0.154 (bench/safe_control.py) ...
      arrival_distance_m: 5.0        # ... over this last stretch: the docking distance (docked.position_m)
      deceleration_mps2: 0.005       # the schedule is reachable braking at this (measured: the MPC brakes
                                     # the ferry at ~0.008; full astern thrust would give ~0.14)
      sway_max_mps: 0.5              # largest |sway| (guidance/speed_limit twist.linear.y)
      preview_s: 60.0                # guidance/speed_limit: least limit over this much sailing ahead
      grid_m: 5.0                    # resolution of the schedule along the route
      narrow_width_beams: 3.0        # a passage (free width across the route) under this many beams ...
      narrow_mps: 1.0                # ... is sailed at no more than this (PIANC 121 one-way channel: ~2.5-3 beams
                                     # for a slow ship; ship_guidance/passages.py); 0 beams: off
    passage:                         # passages sized to the ship (ship_guidance/passages.py, docs/berthing.md)
      min_width_beams: 2.0           # a route through a passage narrower than this (free width across the route,
                                     # outside the berthing stretch) is re-planned round it, else refused naming
                                     # it. Estimate: PIANC 121's basic manoeuvring lane for a ship of poor
                                     # manoeuvrability, 1.8 beams, plus 0.1 beam each side (0: off)
      clearance_beams_per_mps: 0.12  # at speed v the hull keeps this * beam * v from the nearer side.
                                     # Estimate: PIANC 121's bank clearance at slow speed (0.5 beam off hard
                                     # banks, as we read its table) reached at 8 kn (4.1 m/s), the top of its
                                     # slow class, and zero at rest (0: off)
    berthing:                        # how the route ends (ship_guidance/berthing.py, docs/guidance.md)
      manoeuvre: auto                # auto: alongside where a quay lies abeam, else along the berth line |
                                     # line | alongside; a berth's own manoeuvre overrides it
      standoff_beams: 1.5            # alongside: the pre-berth point lies this many beams abeam of the berth
                                     # (42 m for the ferry: room for a 20 deg line-up turn beside the wall)
      quay_detect_beams: 1.0         # a quay within this many beams of a hull side makes a berth alongside
      lateral_mps: 0.15              # alongside: largest sideways speed closing the quay (pilots: <= 0.2)
      lateral_final_mps: 0.08        # ... over the last lateral_final_distance_m (fender design: <= 0.1)
      lateral_final_distance_m: 10.0
      stop_mps: 0.1                  # alongside: speed at the pre-berth point, and the surge limit sideways
    line_up_position_tolerance_m: 5.0  # entry and approach points (onto the berth line): reached only
    line_up_yaw_tolerance_deg: 3.0   #   this close and this aligned, whatever the preset says
    tolerance_preset: cv2            # cv1 | cv2 | cv3 (thesis appendix A) | custom
    tolerance:
      custom_position_m: [40.0, 30.0, 20.0]
      custom_yaw_deg: [30.0, 25.0, 20.0]
      cv1_position_m: [35.0, 30.0, 25.0, 20.0]   # appendix A, read as 4 position tolerances ...
      cv1_yaw_deg: [25.0, 25.0, 25.0]            # ... and 3 yaw tolerances, spread over the route
      cv2_position_m: [30.0, 25.0, 20.0, 15.0]
      cv2_yaw_deg: [25.0, 25.0, 25.0]
      cv3_position_m: [35.0, 30.0, 25.0, 20.0]
      cv3_yaw_deg: [15.0, 15.0, 15.0]
    corridor:                        # guidance/corridor: convex free water around ship and route ahead
      enabled: true
      lookahead_m: 800.0             # route length ahead covered, at most (m) ...
      lookahead_s: 120.0             # ... the distance sailed this long at the speed limit (s) ...
      min_lookahead_m: 60.0          # ... and at least this (m)
      max_half_width_m: 600.0        # the region reaches at most this far from ship and route (m)
      sample_spacing_m: 20.0         # route samples of the seed (m)
      max_cuts: 64                   # half-planes at most
      reuse_steps: 10                # the last corridor answers again, at most this many steps in a row, while
                                     # the waypoint is the same and ship and route ahead lie inside it (0: never) ...
      reuse_clearance_m: 15.0        # ... at least this far from its edge (m): near quays it is grown every step
    abort:                           # thrust authority (contract 6), before and on the final approach
      enabled: true
      share: 0.85                    # abort when mpc/thrust_need exceeds this share of a limit ...
      confirm_steps: 3               # ... on this many steps in a row, every need of each (a 120 s filter's:
                                     # 20 s later), so that one message from another process cannot abort [1, 100]
      hold_s: 600.0                  # the run ends after holding the stand-off point this long (s)
      search_back_m: 1500.0          # stand-off: the clearest route point this far behind the ship
      current_heading_mps: 0.2       # hold bow into an estimated current of at least this (m/s)
      legs_checked: 100              # legs before the berth on which the need is checked (1: berth leg)
    docked:                          # thesis 1.3: within 5 m and 5 deg of the berth
      position_m: 5.0
      heading_deg: 5.0
      speed_mps: 0.2
      hold_s: 30.0

recorder:
  ros__parameters:
    use_sim_time: true
    bag_directory: runs/bag          # must not exist yet (or be empty); ship-gnc run sets it per run
    topics: "/clock,/diagnostics,/ship/pose,/ship/twist,/ship/thrust,/ship/ground_truth,/ship/thrust_cmd,/guidance/reference,/guidance/speed_limit,/guidance/route,/guidance/markers,/guidance/mission_state,/guidance/run_files,/guidance/corridor,/navigation/state,/navigation/odom,/mpc/predicted_path,/mpc/thrust_need"
    flush_period_s: 0.5              # wall seconds between chunk flushes (what SIGKILL can lose)
    discovery_period_s: 0.2          # wall seconds between topic discovery passes
    diagnostics_period_s: 0.5        # wall seconds between its per-topic counts on /diagnostics
    transforms_from: /navigation/odom  # nav_msgs/Odometry whose pose becomes odom -> base_link on /tf
                                     # (and map -> odom on /tf_static) in the bag; "": no /tf
    odom_frame: odom                 # the navigation estimate's frame (REP-105), = map here

live_view:                           # ship-gnc run --live / live_view_node: Foxglove WebSocket server
  ros__parameters:
    use_sim_time: true
    host: 127.0.0.1                  # loopback: this machine only (0.0.0.0 would serve the network)
    port: 8765                       # Foxglove's default; 0: the system chooses (logged)
    topics: "/clock,/diagnostics,/ship/pose,/ship/twist,/ship/thrust,/ship/ground_truth,/ship/thrust_cmd,/guidance/reference,/guidance/speed_limit,/guidance/route,/guidance/markers,/guidance/mission_state,/guidance/corridor,/navigation/odom,/mpc/predicted_path,/mpc/thrust_need"
    transforms_from: /navigation/odom  # nav_msgs/Odometry sent as odom -> base_link on /tf; "": no /tf
    odom_frame: odom                 # the navigation estimate's frame (REP-105), = map here
    discovery_period_s: 0.2          # wall seconds between topic discovery passes
    diagnostics_period_s: 1.0        # wall seconds between its status (clients, messages) on /diagnostics
