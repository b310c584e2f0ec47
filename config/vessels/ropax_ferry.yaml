# A generic large ro-pax ferry, derived from Fossen's supply vessel by Bis similarity scaling.
#
# Derivation: the non-dimensional M'' and D'' of the supply vessel (Fossen, Sagatun & Sorensen 1996;
# MSS VESSELS/supply.m) are kept and made dimensional with this ship's own L = 180 m and
# m = 25 000 t (Fossen 2021, sec. 7.2.2):  M = m diag(1,1,L) M'' diag(1,1,L),
# D = m sqrt(g/L) diag(1,1,L) D'' diag(1,1,L).  Time constants therefore grow by
# sqrt(180/76.2) = 1.54 over the supply vessel's.  This is an approximation: strict geometric
# similarity would give m = 6000 t (180/76.2)^3 = 79 000 t; a ferry is slenderer.  It is a
# plausible model of a ship of this size, not a model of any particular ship.
#
# The thruster limits are the thesis's (sec. 4.4): +-4 MN surge, +-1 MN sway, +-400 MN*m yaw.
vessel:
  name: ropax_ferry
  description: Generic ro-pax ferry, L = 180 m, 25 000 t (Bis-scaled supply vessel)
  source: "Bis scaling of Fossen, Sagatun & Sorensen (1996) / MSS supply.m; limits: thesis sec. 4.4"
  length: {value: 180.0, unit: m}
  beam: {value: 28.0, unit: m}        # typical for a 180 m Baltic ro-pax
  draft: {value: 6.8, unit: m}        # typical
  mass: {value: 25000, unit: t}
  gravity: {value: 9.8, unit: m/s^2}
  rigid_body:
    x_g: {value: 0.0, unit: m}
    radius_of_gyration_z: {value: 45.0, unit: m}     # estimate: 0.25 L (Fossen 2021, sec. 3.3)
  mass_matrix_bis:
    - [1.1274, 0.0, 0.0]
    - [0.0, 1.8902, -0.0744]
    - [0.0, -0.0744, 0.1278]
  damping_matrix_bis:
    - [0.0358, 0.0, 0.0]
    - [0.0, 0.1183, -0.0124]
    - [0.0, -0.0041, 0.0308]
  # Estimates so that the top speed under full thrust is physical (about 24 kn):
  #   surge X_|u|u = 0.5 rho S C_T, S = 1.7 L T + V/T = 5668 m^2, C_T = 0.003, rho = 1025 kg/m^3
  #   sway  Y_|v|v = 0.5 rho L T C_D, C_D = 0.8;  yaw N_|r|r = rho T C_D L^4 / 64
  quadratic_damping:
    surge: {value: 8.7e3, unit: kg/m}
    sway: {value: 5.02e5, unit: kg/m}
    yaw: {value: 9.15e10, unit: kg*m^2}
  thrusters:
    time_constants: {value: [8.0, 8.0, 8.0], unit: s}        # estimate
    min: {value: [-4.0, -1.0, -400.0], unit: [MN, MN, MN*m]}
    max: {value: [4.0, 1.0, 400.0], unit: [MN, MN, MN*m]}
    max_rate: {value: [200.0, 50.0, 20.0], unit: [kN/s, kN/s, MN*m/s]}   # full range in 40 s
    # Estimate: the largest surge force astern (N), 65 % of the 4 MN ahead limit. Derivation: a
    # propeller run astern gives roughly 60-70 % of its ahead bollard pull (blade sections work
    # with the trailing edge leading); the thesis's symmetric +-4 MN surge bound (the MPC's
    # bound in 'min') is kept for comparison with it, this is the limit sailing stern first.
    astern_max_force_n: 2.6e6
  windage:
    frontal_area: {value: 840.0, unit: m^2}    # estimate: beam x 30 m superstructure
    lateral_area: {value: 4500.0, unit: m^2}   # estimate: 180 m x 25 m
    cx: {value: 0.7, unit: "1"}
    cy: {value: 0.8, unit: "1"}
    cn: {value: 0.1, unit: "1"}
