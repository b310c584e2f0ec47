"""visualization_msgs/MarkerArray of the map, the route and the waypoint areas (ROS adapter)."""

from __future__ import annotations

from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ship_guidance.harbour_map import HarbourMap, as_polygons
from ship_guidance.voronoi_planner import Route

LAND = ColorRGBA(r=0.45, g=0.35, b=0.2, a=1.0)
QUAY = ColorRGBA(r=0.9, g=0.9, b=0.9, a=1.0)
ROUTE = ColorRGBA(r=0.1, g=0.5, b=1.0, a=1.0)
AREA = ColorRGBA(r=0.1, g=0.8, b=0.3, a=0.25)


def _line(ns: str, ident: int, frame: str, coords, color: ColorRGBA, width_m: float) -> Marker:
    marker = Marker(ns=ns, id=ident, type=Marker.LINE_STRIP, action=Marker.ADD, color=color)
    marker.header.frame_id = frame
    marker.pose.orientation.w = 1.0
    marker.scale.x = width_m
    marker.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in coords]
    return marker


def map_and_route_markers(harbour: HarbourMap, route: Route, position_tol_m: list[float], frame: str) -> MarkerArray:
    """Land rings and quays, the route polyline, and a disc of each waypoint's tolerance."""
    markers = []
    ident = 0
    for poly in as_polygons(harbour.land):
        for ring in (poly.exterior, *poly.interiors):
            markers.append(_line("land", ident, frame, ring.coords, LAND, 3.0))
            ident += 1
    for quay in harbour.quays:
        markers.append(_line("quay", ident, frame, quay.coords, QUAY, 5.0))
        ident += 1
    markers.append(_line("route", 0, frame, [(w.x_m, w.y_m) for w in route.waypoints], ROUTE, 4.0))
    for i, (wp, tol) in enumerate(zip(route.waypoints, position_tol_m)):
        disc = Marker(ns="waypoint_areas", id=i, type=Marker.CYLINDER, action=Marker.ADD, color=AREA)
        disc.header.frame_id = frame
        disc.pose.position.x, disc.pose.position.y = wp.x_m, wp.y_m
        disc.pose.orientation.w = 1.0
        disc.scale.x = disc.scale.y = 2.0 * tol
        disc.scale.z = 0.5
        markers.append(disc)
    return MarkerArray(markers=markers)
