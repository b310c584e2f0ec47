# A 200 m wide channel with a 45 degree dog-leg ending in a basin with a quay.
scenario:
  name: dogleg_channel
  map: ../maps/dogleg_channel.geojson
  vessel: ropax_ferry
  start: {x_east_m: 0.0, y_north_m: -300.0, heading_nautical_deg: 0.0}
  berth: {x_east_m: 1270.0, y_north_m: 3830.0, heading_nautical_deg: 45.0}
  limits: {time_s: 4000.0}
