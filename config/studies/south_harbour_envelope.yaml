# Where is docking in South Harbour safe? The ferry's docking under a current of 0.25-1 m/s
# setting toward each of 8 directions, each with two measurement-noise seeds and the
# estimator on: 64 direct cases. Headings nautical (current sets *toward*).
# Run: make study   (or .venv/lib/ship_gnc_bringup/ship-gnc sweep south_harbour_envelope)
# Figures: envelope_outcome.png (share docked per cell), envelope_clearance.png (smallest
# hull clearance per cell) over current speed x direction.
sweep:
  name: south_harbour_envelope
  scenario: south_harbour
  base:
    navigation: {estimator.enabled: true}
  grid:
    current_speed_mps: [0.25, 0.5, 0.75, 1.0]
    current_toward_deg: {start: 0.0, stop: 315.0, step: 45.0}
    noise_seed: [1, 2]
