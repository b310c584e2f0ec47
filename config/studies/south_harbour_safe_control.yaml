# Issue 9: South Harbour with the MPC's safety rows (corridor obstacle rows, speed rows) and
# the thrust-authority abort on, and the same cases with them off (the controller before
# issue 9). A plain sweep file: `ship-gnc sweep config/studies/south_harbour_safe_control.yaml`
# (direct, in parallel), or each case through ship_gnc_bringup.direct.run_direct with the
# case's sections as overrides. Headings nautical: current sets *toward*, wind blows *from*.
# Raw measurements ("no estimator") rely on the MPC's increment observer (default gains 0.1,
# config/ship_gnc.yaml: mpc increment_observer); one case shows them with it off (the thesis).
# Targets (issue 9): noise (estimator off and on), 0.5 m/s cross current, wind 20 m/s: docked,
# hull never touching, >= 5 m from land and quays when faster than 1 m/s, arrival <= 0.15 m/s;
# 1.0 m/s cross current: aborted, hull >= 20 m from land for the whole run.
sweep:
  name: south_harbour_safe_control
  scenario: south_harbour
  cases:
    - name: calm, constraints on
    - name: noise, no estimator, constraints on
      disturbances: {noise: {enabled: true}}
    - name: noise, no estimator, increment observer off (thesis), constraints on
      disturbances: {noise: {enabled: true}}
      mpc: {increment_observer.pose_gain: 1.0, increment_observer.velocity_gain: 1.0}
    - name: noise, estimator on, constraints on
      disturbances: {noise: {enabled: true}}
      navigation: {estimator.enabled: true}
    - name: current 0.5 m/s toward east, constraints on
      disturbances: {current: {speed_mps: 0.5, set_toward_deg: 90.0}}
    - name: current 1.0 m/s toward east, constraints on
      disturbances: {current: {speed_mps: 1.0, set_toward_deg: 90.0}}
    - name: wind 20 m/s from west, constraints on
      disturbances: {wind: {speed_mps: 20.0, from_deg: 270.0}}
    - name: wind 20 m/s from west, constraints on, abort share 0.95
      disturbances: {wind: {speed_mps: 20.0, from_deg: 270.0}}
      guidance: {abort.share: 0.95}
    - name: calm, constraints off
      mpc: {constraints.obstacle.enabled: false, constraints.speed.enabled: false}
      guidance: {abort.enabled: false}
    - name: noise, no estimator, constraints off
      disturbances: {noise: {enabled: true}}
      mpc: {constraints.obstacle.enabled: false, constraints.speed.enabled: false}
      guidance: {abort.enabled: false}
    - name: noise, estimator on, constraints off
      disturbances: {noise: {enabled: true}}
      navigation: {estimator.enabled: true}
      mpc: {constraints.obstacle.enabled: false, constraints.speed.enabled: false}
      guidance: {abort.enabled: false}
    - name: current 0.5 m/s toward east, constraints off
      disturbances: {current: {speed_mps: 0.5, set_toward_deg: 90.0}}
      mpc: {constraints.obstacle.enabled: false, constraints.speed.enabled: false}
      guidance: {abort.enabled: false}
    - name: current 1.0 m/s toward east, constraints off
      disturbances: {current: {speed_mps: 1.0, set_toward_deg: 90.0}}
      mpc: {constraints.obstacle.enabled: false, constraints.speed.enabled: false}
      guidance: {abort.enabled: false}
    - name: wind 20 m/s from west, constraints off
      disturbances: {wind: {speed_mps: 20.0, from_deg: 270.0}}
      mpc: {constraints.obstacle.enabled: false, constraints.speed.enabled: false}
      guidance: {abort.enabled: false}
    - name: noise seed 1, no estimator, constraints on
      disturbances: {seed: 1, noise: {enabled: true}}
    - name: noise seed 2, no estimator, constraints on
      disturbances: {seed: 2, noise: {enabled: true}}
    - name: noise seed 3, no estimator, constraints on
      disturbances: {seed: 3, noise: {enabled: true}}
    - name: noise seed 4, no estimator, constraints on
      disturbances: {seed: 4, noise: {enabled: true}}
    - name: noise seed 5, no estimator, constraints on
      disturbances: {seed: 5, noise: {enabled: true}}
    - name: noise seed 6, no estimator, constraints on
      disturbances: {seed: 6, noise: {enabled: true}}
    - name: noise seed 7, no estimator, constraints on
      disturbances: {seed: 7, noise: {enabled: true}}
    - name: noise seed 8, no estimator, constraints on
      disturbances: {seed: 8, noise: {enabled: true}}
    - name: noise seed 1, estimator on, constraints on
      disturbances: {seed: 1, noise: {enabled: true}}
      navigation: {estimator.enabled: true}
    - name: noise seed 2, estimator on, constraints on
      disturbances: {seed: 2, noise: {enabled: true}}
      navigation: {estimator.enabled: true}
    - name: noise seed 3, estimator on, constraints on
      disturbances: {seed: 3, noise: {enabled: true}}
      navigation: {estimator.enabled: true}
    - name: noise seed 4, estimator on, constraints on
      disturbances: {seed: 4, noise: {enabled: true}}
      navigation: {estimator.enabled: true}
    - name: noise seed 5, estimator on, constraints on
      disturbances: {seed: 5, noise: {enabled: true}}
      navigation: {estimator.enabled: true}
    - name: noise seed 6, estimator on, constraints on
      disturbances: {seed: 6, noise: {enabled: true}}
      navigation: {estimator.enabled: true}
    - name: noise seed 7, estimator on, constraints on
      disturbances: {seed: 7, noise: {enabled: true}}
      navigation: {estimator.enabled: true}
    - name: noise seed 8, estimator on, constraints on
      disturbances: {seed: 8, noise: {enabled: true}}
      navigation: {estimator.enabled: true}
