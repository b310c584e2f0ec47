# Model mismatch (issue 17): the estimator's and the MPC's models off the plant's by +/-20 % in
# damping (D and d) and in added mass (M_A), the plant keeping the vessel file's; the ferry docks
# in South Harbour under a 0.5 or 0.75 m/s current toward four directions, one noise seed, the
# estimator on: 2 x 2 x 2 x 4 = 32 direct cases. Targets: no contact; the docked share of the
# matched-model envelope (south_harbour_envelope) at <= 0.75 m/s kept.
# Run: .venv/lib/ship_gnc_bringup/ship-gnc sweep south_harbour_mismatch
sweep:
  name: south_harbour_mismatch
  scenario: south_harbour
  base:
    navigation: {estimator.enabled: true}
  grid:
    model_damping_scale: [0.8, 1.2]
    model_added_mass_scale: [0.8, 1.2]
    current_speed_mps: [0.5, 0.75]
    current_toward_deg: {start: 0.0, stop: 270.0, step: 90.0}
    noise_seed: [1]
