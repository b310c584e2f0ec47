# Thesis appendix A side by side: the terminal weights Q_f1 / Q_f2 (raw SI, the thesis's
# 9-state MPC) beside this project's default scaled weights, crossed with the three
# waypoint-switching tolerance sets cv1-cv3, on the South Harbour docking (calm, direct runs).
# The soft-constraint variants S1/S2 are not here: they need an MPC parameter that switches
# the soft thrust bounds' slack off (presets.yaml, soft_constraints).
# Run: .venv/lib/ship_gnc_bringup/ship-gnc sweep thesis_appendix_a --out runs/thesis_appendix_a
sweep:
  name: thesis_appendix_a
  scenario: south_harbour
  grid:
    weights: [scaled, Qf1, Qf2]
    switching: [cv1, cv2, cv3]
