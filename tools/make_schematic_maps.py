"""Writes config/maps/*.geojson: the schematic harbour maps of ship-gnc.

The South Harbour map is an approximation drawn by hand in local metres around the
Kustaanmiekka strait (origin 60.1435 N, 24.9870 E): island and shore outlines are
simplified polygons placed after the public geography of Helsinki (Suomenlinna west of the
strait, Vallisaari east of it, the Olympia quay on the west shore of South Harbour,
Katajanokka to the north-east; place names as on OpenStreetMap; the strait's navigable
width of about 80 m as the project brief gives it). It is not traced from survey data
and NOT FOR NAVIGATION.  Run: .venv/bin/python tools/make_schematic_maps.py
"""

from __future__ import annotations

import json
from pathlib import Path

from shapely.geometry import LineString, Polygon, box, mapping

OUT = Path(__file__).resolve().parent.parent / "config" / "maps"
NOTE = "Schematic approximation for simulation only. NOT FOR NAVIGATION."


def feature(geom, **props) -> dict:
    return {"type": "Feature", "properties": props, "geometry": mapping(geom)}


def collection(name: str, origin: tuple[float, float], features: list[dict], description: str) -> dict:
    return {"type": "FeatureCollection", "name": name,
            "ship_gnc": {"frame": "local", "origin": {"lat_deg": origin[0], "lon_deg": origin[1]},
                         "description": description, "note": NOTE},
            "features": features}


def south_harbour() -> dict:
    suomenlinna = Polygon([(-1400, -550), (-300, -550), (-40, -250), (-40, 250), (-200, 600), (-600, 950),
                           (-1400, 900)])
    vallisaari = Polygon([(40, -250), (350, -700), (1300, -700), (1300, 700), (300, 800), (40, 250)])
    mainland = Polygon([(-4000, 800), (-2200, 800), (-1700, 1300), (-1800, 1600), (-1950, 1650), (-1950, 2050),
                        (-2150, 2250), (-2150, 2450), (-1800, 2750), (-1300, 2750), (-1300, 2450), (-400, 2350),
                        (-200, 2600), (0, 3600), (-4000, 3600)])
    luoto = Polygon([(-1560, 990), (-1460, 990), (-1460, 1080), (-1560, 1080)])
    quay = LineString([(-1950, 1650), (-1950, 2050)])
    # harbour speed limit north of the strait (schematic, an estimate: 3 kn ~ 1.5 m/s in the inner
    # harbour, as ports commonly post; not the Port of Helsinki's actual rule)
    inner_harbour = Polygon([(-4000, 800), (1300, 800), (1300, 3600), (-4000, 3600)])
    features = [
        feature(suomenlinna, kind="land", name="Suomenlinna (Kustaanmiekka, Susisaari, Iso Mustasaari)"),
        feature(vallisaari, kind="land", name="Vallisaari"),
        feature(mainland, kind="land", name="Helsinki mainland (Kaivopuisto, Eira, city centre, Katajanokka)"),
        feature(luoto, kind="land", name="Luoto"),
        feature(quay, kind="quay", name="Olympia quay (Olympiaranta)"),
        feature(inner_harbour, kind="speed_zone", name="South Harbour speed limit (schematic)", max_speed_mps=1.5),
    ]
    return collection("helsinki_south_harbour", (60.1435, 24.9870), features,
                      "Approach from the sea through the Kustaanmiekka strait (~80 m) to the Olympia quay")


def dogleg() -> dict:
    centre = LineString([(0, -500), (0, 2000), (1500, 3500)])
    water = centre.buffer(100, cap_style="flat", join_style="mitre")
    basin = Polygon([(1400, 3200), (1900, 3700), (1500, 4100),
                     (1000, 3600)])
    water = water.union(basin)
    land = box(-1500, -1000, 3500, 5000).difference(water)
    quay = LineString([(1000, 3600), (1500, 4100)])
    return collection("dogleg_channel", (60.0, 25.0),
                      [feature(land, kind="land", name="channel banks"), feature(quay, kind="quay", name="basin quay")],
                      "A 200 m wide channel with a 45 degree dog-leg ending in a basin with a quay")


def open_water() -> dict:
    land = box(-5000, -5000, 5000, 5000).difference(box(-4000, -4000, 4000, 4000))
    return collection("open_water", (60.0, 25.0), [feature(land, kind="land", name="distant shore")],
                      "8 km x 8 km of open water inside a distant shore, for step tests")


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, doc in (("helsinki_south_harbour", south_harbour()), ("dogleg_channel", dogleg()),
                      ("open_water", open_water())):
        (OUT / f"{name}.geojson").write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {OUT / name}.geojson")


if __name__ == "__main__":
    main()
