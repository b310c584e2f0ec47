# Named presets a sweep study can put on an axis (weights, soft_constraints, switching):
# each is a set of overrides deep-merged into the scenario (sections as in run_direct), so
# no preset needs code of its own (TEAM contract 9). A study may add its own under `presets:`.
presets:
  weights:
    scaled:                      # the default: weights per metre, degree and bound (README "MPC")
      mpc: {weights_preset: scaled}
    Qf2:                         # thesis appendix A terminal weight Q_f2, raw SI, y = all 9 states;
      mpc:                       # the vector config/ship_gnc.yaml carries as the thesis preset
        weights_preset: thesis
        thesis.q_terminal: [1.0, 1.0, 1.0e10, 0.0, 0.0, 0.0, 1.0e8, 1.0e8, 1.0e8]
    Qf1:                         # thesis appendix A: Q_f1 = diag([1 1 1e10 1e8 1e8 1e8 1e8 1e8 1e8])
      mpc:                       # (velocities weighted too; the thesis found Q_f2 reaches waypoints earlier)
        weights_preset: thesis
        thesis.q_terminal: [1.0, 1.0, 1.0e10, 1.0e8, 1.0e8, 1.0e8, 1.0e8, 1.0e8, 1.0e8]
  soft_constraints: {}           # S1/S2 (soft thrust bounds off/on) need an MPC parameter that
                                 # switches the slack off; a study defines them once that exists
  switching:                     # the guidance switching tolerances of thesis appendix A
    cv1: {guidance: {tolerance_preset: cv1}}
    cv2: {guidance: {tolerance_preset: cv2}}
    cv3: {guidance: {tolerance_preset: cv3}}
