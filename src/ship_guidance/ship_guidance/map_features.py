"""What each feature of a harbour map is: land, quay, speed zone, or explicitly ignored.

Nothing in a map is dropped without a word (issue 18): every feature is classified by the
first rule that matches, in this order, and a feature no rule matches is an error naming it.

1. ``kind`` (the project's own key): ``land`` | ``obstacle`` -> land, ``quay`` -> quay,
   ``speed_zone`` -> speed zone, ``ignore`` -> ignored.  Any other value is an error (a
   mistyped ``kind: lava`` no longer drops a channel's banks), unless the scenario's
   ``land_property`` is ``kind`` and lists it in ``land_values``.
2. The scenario's own land rule: ``properties[land_property]`` in ``land_values`` -> land.
   It only adds land: a map whose land is tagged otherwise keeps it.
3. Declared ignore rules (the map's ``ship_gnc.ignore`` and the scenario's ``map_ignore``):
   ``"key"`` (any value) or ``"key=value"``; the feature is counted and listed as ignored.
4. A numeric ``max_speed_mps`` -> speed zone.
5. OpenStreetMap tags (:data:`OSM_LAND`, :data:`OSM_QUAY`): ``natural=coastline|land|
   bare_rock|...``, ``place=island|islet``, ``man_made=breakwater|pier|groyne|...``,
   ``landuse=*``, ``building=*`` -> land; ``man_made=quay`` as a line -> quay (as an area:
   land).  ``natural=water|bay|strait`` and ``place=sea|ocean`` are the sea: ignored, listed.
6. Anything else: an error naming the file, the feature (index, id, name) and its keys.

A feature's class must fit its geometry: land is an area, a closed line (a ring, as OSM
draws small islands) or an open line with a width (a pier, a breakwater, a coastline way:
made an obstacle ``width`` metres wide, default :data:`DEFAULT_LINE_WIDTH_M`); a quay is a
LineString or a MultiLineString (each part one quay); a speed zone is an area.  A point is
never an obstacle (it has no size): a land-tagged point is an error unless ignored.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

LAND, QUAY, SPEED_ZONE, IGNORED = "land", "quay", "speed zone", "ignored"
KIND_KEY = "kind"
KIND_VALUES = {"land": LAND, "obstacle": LAND, "quay": QUAY, "speed_zone": SPEED_ZONE, "ignore": IGNORED}
# a pier, breakwater or coastline drawn as an open line is an obstacle this wide (m) unless its
# ``width`` property says otherwise: 10 m is a narrow pier or a rubble breakwater's crest
# (estimate; OSM's ``width`` tag is metres)
DEFAULT_LINE_WIDTH_M = 10.0
MAX_LINE_WIDTH_M = 1000.0
OSM_LAND: dict[str, frozenset[str] | None] = {  # None: any value
    "natural": frozenset({"coastline", "land", "bare_rock", "rock", "stone", "cliff", "beach", "sand", "shingle",
                          "scree", "reef", "shoal", "wood", "scrub", "heath", "grassland", "wetland", "glacier"}),
    "place": frozenset({"island", "islet"}),
    "man_made": frozenset({"breakwater", "pier", "groyne", "quay", "dyke", "embankment"}),
    "landuse": None,
    "building": None,
}
OSM_QUAY = ("man_made", "quay")  # as a line: the quay a ship berths at
OSM_SEA: dict[str, frozenset[str]] = {"natural": frozenset({"water", "bay", "strait"}),
                                      "place": frozenset({"sea", "ocean"})}
IGNORE_RULE = re.compile(r"^[^=\s][^=]{0,99}(=[^=]{1,100})?$")
_WIDTH = re.compile(r"^\s*([0-9]+(?:\.[0-9]+)?)\s*(?:m)?\s*$")


class FeatureError(ValueError):
    """A feature that cannot be classified: ``key`` (under the feature) and the problem."""

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(problem)
        self.key, self.problem = key, problem


@dataclass(frozen=True)
class Rules:
    """The classification rules of one load: the scenario's land rule and the ignore rules."""

    land_property: str = KIND_KEY
    land_values: tuple[str, ...] = ("land", "obstacle")
    ignore: tuple[str, ...] = ()

    def ignored_by(self, props: Mapping[str, object]) -> str | None:
        """The ignore rule that matches ``props``, or None."""
        for rule in self.ignore:
            key, _, value = rule.partition("=")
            if key in props and (not value or _text(props[key]) == value):
                return rule
        return None


def check_ignore_rules(rules: Iterable[object]) -> tuple[str, ...]:
    """Ignore rules as declared: each ``"key"`` or ``"key=value"`` (a string, at most 200
    characters); raises ValueError naming the bad one."""
    out = []
    for rule in rules:
        if not isinstance(rule, str) or not IGNORE_RULE.match(rule):
            raise ValueError(f"an ignore rule is \"key\" or \"key=value\", got {rule!r:.60}")
        out.append(rule)
    return tuple(out)


def classify(props: Mapping[str, object], gtype: str, rules: Rules) -> tuple[str, str]:
    """(class, why) of one feature; raises :class:`FeatureError` for one no rule classifies."""
    land_rule = rules.land_property != KIND_KEY and _text(props.get(rules.land_property)) in rules.land_values
    if KIND_KEY in props:
        kind = props[KIND_KEY]
        if rules.land_property == KIND_KEY and _text(kind) in rules.land_values:
            return _checked(LAND, props, f"kind={kind}")
        if not isinstance(kind, str) or kind not in KIND_VALUES:
            if land_rule:  # the scenario's rule says land: a kind it does not know does not veto that
                return _checked(LAND, props, f"{rules.land_property}={props[rules.land_property]}")
            raise FeatureError(f"properties.{KIND_KEY}",
                               f"kind {kind!r:.40} is not one of {sorted(KIND_VALUES)} "
                               f"(nor of the scenario's land_values {list(rules.land_values)[:10]})")
        return _checked(KIND_VALUES[kind], props, f"kind={kind}")
    if land_rule:
        return _checked(LAND, props, f"{rules.land_property}={props[rules.land_property]}")
    rule = rules.ignored_by(props)
    if rule is not None:
        return IGNORED, f"ignore rule '{rule}'"
    if "max_speed_mps" in props:
        return SPEED_ZONE, "max_speed_mps"
    for key, values in OSM_LAND.items():
        value = _text(props.get(key))
        if value is not None and (values is None or value in values) and not (key == "building" and value == "no"):
            if (key, value) == OSM_QUAY and gtype in ("LineString", "MultiLineString"):
                return QUAY, f"{key}={value}"
            return LAND, f"{key}={value}"
    for key, values in OSM_SEA.items():
        if _text(props.get(key)) in values:
            return IGNORED, f"{key}={props[key]} (the sea)"
    shown = ", ".join(f"{k}={_text(v) or type(v).__name__}"[:40] for k, v in list(props.items())[:6]) or "none"
    raise FeatureError("properties",
                       f"not classified (properties: {shown}): mark it kind: land|obstacle|quay|speed_zone|ignore, "
                       "tag it with OpenStreetMap land tags, or declare an ignore rule (ship_gnc.ignore or the "
                       "scenario's map_ignore)")


def _checked(cls: str, props: Mapping[str, object], why: str) -> tuple[str, str]:
    if cls != SPEED_ZONE and "max_speed_mps" in props:
        raise FeatureError("properties.max_speed_mps",
                           f"a feature is one thing: this one is {cls} ({why}) and also has max_speed_mps "
                           "(make the speed zone its own feature)")
    return cls, why


def line_width_m(props: Mapping[str, object]) -> float:
    """The obstacle width (m) of a land feature drawn as an open line: its ``width`` (a number
    or OSM's ``"12"``/``"12 m"``), else :data:`DEFAULT_LINE_WIDTH_M`."""
    if "width" not in props:
        return DEFAULT_LINE_WIDTH_M
    raw = props["width"]
    value: float | None = None
    if isinstance(raw, (int, float)) and not isinstance(raw, bool):
        value = float(raw)
    elif isinstance(raw, str) and (m := _WIDTH.match(raw)):
        value = float(m.group(1))
    if value is None or not (math.isfinite(value) and 0.0 < value <= MAX_LINE_WIDTH_M):
        raise FeatureError("properties.width",
                           f"width {raw!r:.40} is not a width in metres in (0, {MAX_LINE_WIDTH_M:g}]")
    return value


def _text(value: object) -> str | None:
    """A property value as a tag value: strings as they are, else None (numbers, lists...)."""
    return value if isinstance(value, str) else None
