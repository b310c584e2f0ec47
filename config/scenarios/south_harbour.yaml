# Helsinki South Harbour (thesis scenario): from the sea through the Kustaanmiekka strait to
# the Olympia quay. The map is a schematic approximation, NOT FOR NAVIGATION.
# Poses: metres east/north of the map origin; headings nautical (degrees clockwise from north).
scenario:
  name: south_harbour
  description: Ro-pax ferry from open water through Kustaanmiekka to the Olympia quay
  map: ../maps/helsinki_south_harbour.geojson
  vessel: ropax_ferry
  start: {x_east_m: 150.0, y_north_m: -2200.0, heading_nautical_deg: 350.0}
  # manoeuvre: line keeps the demo's approach along the berth line (README's numbers, the graph tests);
  # the default (auto) plans this berth alongside, starboard side to: docked in a direct run at 5590 s,
  # 3.3 m from the berth, least hull clearance 9.1 m (docs/guidance.md)
  berth: {x_east_m: -1930.0, y_north_m: 1850.0, heading_nautical_deg: 180.0, manoeuvre: line}
  disturbances: {}
  limits: {time_s: 6000.0}
