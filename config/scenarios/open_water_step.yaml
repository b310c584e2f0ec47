# The thesis's step test (4.2/4.3) as a scenario: 50 m north, 50 m east, heading 50 deg.
scenario:
  name: open_water_step
  map: ../maps/open_water.geojson
  vessel: ropax_ferry
  start: {x_east_m: 0.0, y_north_m: 0.0, heading_nautical_deg: 0.0}
  berth: {x_east_m: 50.0, y_north_m: 50.0, heading_nautical_deg: 50.0}
  guidance: {approach_distance_m: 0.0}
  limits: {time_s: 2000.0}
