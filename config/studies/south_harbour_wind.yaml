# Which winds can the ferry dock in? South Harbour under a steady wind of 10, 15 and 20 m/s
# blowing from each of 8 directions, measurement noise on and the estimator on: 24 direct
# cases. Headings nautical (wind blows *from*). Issue 9 asks for docking at 20 m/s; whether
# the ferry can depends on the direction: abeam of the berth (which heads 180, so wind from
# 90 or 270) the Fossen wind model needs ~88 % of its 1 MN sway thrust to hold the berth,
# over the 85 % abort share, so those cases must end `aborted` (never a contact).
# Run: .venv/lib/ship_gnc_bringup/ship-gnc sweep south_harbour_wind --out runs/wind
sweep:
  name: south_harbour_wind
  scenario: south_harbour
  base:
    disturbances: {noise: {enabled: true}}
    navigation: {estimator.enabled: true}
  grid:
    wind_speed_mps: [10.0, 15.0, 20.0]
    wind_from_deg: {start: 0.0, stop: 315.0, step: 45.0}
