# A 200 m wide channel with a 45 degree dog-leg ending in a turning basin; the berth is a
# station-keeping pose in the basin, on the heading of the second leg.
scenario:
  name: dogleg_channel
  map: ../maps/dogleg_channel.geojson
  vessel: ropax_ferry
  start: {x_east_m: 0.0, y_north_m: -300.0, heading_nautical_deg: 0.0}
  berth: {x_east_m: 1450.0, y_north_m: 3650.0, heading_nautical_deg: 45.0}
  guidance: {approach_distance_m: 150.0}
  limits: {time_s: 4000.0}
