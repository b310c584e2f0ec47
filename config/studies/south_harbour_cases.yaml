# The named cases of south_harbour_disturbances.yaml (docking_study, one graph per case) as
# a sweep: the same disturbances, run by `ship-gnc sweep` (direct, in parallel, resumable;
# add --graph to run them through the processes as docking_study does).
sweep:
  name: south_harbour_cases
  scenario: south_harbour
  cases:
    - name: calm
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
