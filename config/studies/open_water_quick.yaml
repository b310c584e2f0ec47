# A quick sweep: the thesis's open-water step (50 m north, 50 m east, 50 deg) under a current
# from every direction and two noise seeds, 600 s each. For tests, benchmarks, a first look.
# Run: .venv/lib/ship_gnc_bringup/ship-gnc sweep open_water_quick
sweep:
  name: open_water_quick
  scenario: open_water_step
  base: {limits: {time_s: 600.0}}
  grid:
    current_speed_mps: [0.0, 0.25, 0.5]
    current_toward_deg: {start: 0.0, stop: 270.0, step: 90.0}
    noise_seed: [1, 2]
