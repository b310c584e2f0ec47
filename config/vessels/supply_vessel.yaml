# Fossen's supply vessel, the dynamic-positioning model of MSS VESSELS/supply.m.
#
# Source of L, m, M'' and D'': T. I. Fossen, S. I. Sagatun and A. J. Sorensen (1996),
# "Identification of Dynamically Positioned Ships", Control Engineering Practice 4(3):369-376,
# as coded in the Marine Systems Simulator (MSS), VESSELS/supply.m (Bis system, g = 9.8 m/s^2).
#
# Not in that source, and marked "estimate" below: beam, draft, radius of gyration (used only to
# split M into M_RB + M_A for the Coriolis terms), quadratic damping, windage and thrusters.
vessel:
  name: supply_vessel
  description: Offshore supply vessel, L = 76.2 m, 6000 t (linear DP model plus estimates)
  source: "Fossen, Sagatun & Sorensen (1996) CEP 4(3):369-376; MSS VESSELS/supply.m"
  length: {value: 76.2, unit: m}
  beam: {value: 18.8, unit: m}        # estimate, typical for a 76 m PSV
  draft: {value: 6.0, unit: m}        # estimate
  mass: {value: 6000, unit: t}
  gravity: {value: 9.8, unit: m/s^2}  # Bis normalisation value used by supply.m
  rigid_body:
    x_g: {value: 0.0, unit: m}        # CO at CG, as thesis 2.30 assumes
    radius_of_gyration_z: {value: 19.05, unit: m}   # estimate: 0.25 L (Fossen 2021, sec. 3.3)
  # Non-dimensional M'' = M''_RB + M''_A and D'' (supply.m, Mbis and Dbis).
  mass_matrix_bis:
    - [1.1274, 0.0, 0.0]
    - [0.0, 1.8902, -0.0744]
    - [0.0, -0.0744, 0.1278]
  damping_matrix_bis:
    - [0.0358, 0.0, 0.0]
    - [0.0, 0.1183, -0.0124]
    - [0.0, -0.0041, 0.0308]
  # Estimates so that the top speed under full thrust is physical (about 17 kn):
  #   surge X_|u|u = 0.5 rho S C_T, S = 1.7 L T + V/T = 1753 m^2, C_T = 0.004, rho = 1025 kg/m^3
  #   sway  Y_|v|v = 0.5 rho L T C_D, cross-flow drag C_D = 0.8
  #   yaw   N_|r|r = rho T C_D L^4 / 64 (strip integral of the cross-flow drag)
  quadratic_damping:
    surge: {value: 3.6e3, unit: kg/m}
    sway: {value: 1.87e5, unit: kg/m}
    yaw: {value: 2.59e9, unit: kg*m^2}
  # Thrusters: the ferry's limits (thesis 4.4) Bis-scaled by m g (forces) and m g L (moment).
  thrusters:
    time_constants: {value: [5.0, 5.0, 5.0], unit: s}        # estimate
    min: {value: [-0.96, -0.24, -40.6], unit: [MN, MN, MN*m]}
    max: {value: [0.96, 0.24, 40.6], unit: [MN, MN, MN*m]}
    max_rate: {value: [48.0, 12.0, 2.03], unit: [kN/s, kN/s, MN*m/s]}
    # Estimate: the largest surge force astern (N), 65 % of the 0.96 MN ahead limit (a propeller
    # run astern gives roughly 60-70 % of its ahead bollard pull); see ropax_ferry.yaml.
    astern_max_force_n: 6.24e5
  # Fossen (2021) sec. 10.1 simple wind model, mid-range coefficients; areas are estimates.
  windage:
    frontal_area: {value: 225.0, unit: m^2}
    lateral_area: {value: 760.0, unit: m^2}
    cx: {value: 0.7, unit: "1"}
    cy: {value: 0.8, unit: "1"}
    cn: {value: 0.1, unit: "1"}
