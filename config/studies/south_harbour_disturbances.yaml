# Docking in South Harbour under current, wind and measurement noise (the thesis studies
# them one at a time; here also combined and past what the thrusters can hold).
# Each case replaces these sections of the base scenario: disturbances, navigation,
# guidance, limits. Headings nautical: current sets *toward*, wind blows *from*.
# Run: make study   (or .venv/lib/ship_gnc_sim/docking_study south_harbour_disturbances)
study:
  name: south_harbour_disturbances
  scenario: south_harbour
  cases:
    - name: calm
      disturbances: {}
    - name: current 0.5 m/s toward east
      disturbances: {current: {speed_mps: 0.5, set_toward_deg: 90.0}}
    - name: current 1.0 m/s toward east
      disturbances: {current: {speed_mps: 1.0, set_toward_deg: 90.0}}
    - name: wind 15 m/s from west
      disturbances: {wind: {speed_mps: 15.0, from_deg: 270.0}}
    - name: wind 20 m/s from west
      disturbances: {wind: {speed_mps: 20.0, from_deg: 270.0}}
    - name: thesis upper bias
      disturbances: {bias: {force_north_n: 1.0e6, force_east_n: 1.0e5, moment_down_nm: 1.0e5}}
    - name: noise, no estimator
      disturbances: {noise: {enabled: true}}
    - name: noise, estimator on
      disturbances: {noise: {enabled: true}}
      navigation: {estimator.enabled: true}
    - name: current 0.5 + wind 15 + noise, estimator
      disturbances:
        current: {speed_mps: 0.5, set_toward_deg: 90.0}
        wind: {speed_mps: 15.0, from_deg: 270.0}
        noise: {enabled: true}
      navigation: {estimator.enabled: true}
