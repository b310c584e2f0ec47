# Helsinki South Harbour (thesis scenario): from the sea through the Kustaanmiekka strait to
# the Olympia quay. The map is a schematic approximation, NOT FOR NAVIGATION.
# Poses: metres east/north of the map origin; headings nautical (degrees clockwise from north).
scenario:
  name: south_harbour
  description: Ro-pax ferry from open water through Kustaanmiekka to the Olympia quay
  map: ../maps/helsinki_south_harbour.geojson
  vessel: ropax_ferry
  start: {x_east_m: 150.0, y_north_m: -2200.0, heading_nautical_deg: 350.0}
  berth: {x_east_m: -1930.0, y_north_m: 1850.0, heading_nautical_deg: 180.0}
  disturbances: {}
  limits: {time_s: 6000.0}
