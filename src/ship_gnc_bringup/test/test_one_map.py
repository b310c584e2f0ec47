"""One map for every consumer (issue 18, item 1): the planner and guidance (``build_mission``),
``ship-gnc run``'s and the launch's check and judge (``check_run_inputs``, ``load_scenario``),
the launch's supervisor (``check_map_digest``) and the report (the map in the bag's
``guidance/run_files``) all build the run's map through the one checked loader, from one
text, and agree on its digest; a map that loader refuses is refused on every path, and a map
file changed after the run checked it is refused by guidance, not planned on.  No ROS.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import shapely

from gnc_testkit import CONFIG
from ship_gnc_bag.report import _run_map
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.run_files import read_run_files
from ship_gnc_common.stack_config import node_defaults, resolve_vessel_file
from ship_gnc_run.stack import check_run_inputs
from ship_guidance.mission import build_mission, check_map_digest
from ship_guidance.scenario import load_run_files_scenario, load_scenario

MAP = CONFIG / "maps" / "helsinki_south_harbour.geojson"


def _scenario(tmp_path: Path, doc: dict) -> Path:
    """South Harbour's scenario on a copy of its map (``doc``) in ``tmp_path``."""
    (tmp_path / "map.geojson").write_text(json.dumps(doc))
    text = (CONFIG / "scenarios" / "south_harbour.yaml").read_text()
    path = tmp_path / "scenario.yaml"
    path.write_text(text.replace("../maps/helsinki_south_harbour.geojson", "map.geojson"))
    return path


def _unclassified() -> dict:
    doc = json.loads(MAP.read_text())
    doc["features"].append({"type": "Feature", "properties": {"highway": "primary", "name": "ring road"},
                            "geometry": {"type": "LineString", "coordinates": [[0, 0], [100, 100]]}})
    return doc


def _run_files(scenario_file: Path, map_text: str | None = None) -> list:
    sc = load_scenario(scenario_file)
    return read_run_files(scenario_file, sc.map_path, resolve_vessel_file(sc.vessel), map_text)


def test_a_map_the_checked_loader_refuses_is_refused_on_every_consumer_path(tmp_path):
    scenario = _scenario(tmp_path, _unclassified())
    index = len(json.loads(MAP.read_text())["features"])
    paths = {
        "load_scenario (ship-gnc run's judge, the supervisor, the report)": lambda: load_scenario(scenario),
        "build_mission (the guidance node, the planner)": lambda: build_mission(
            {**node_defaults("guidance"), "scenario": str(scenario)}, "test"),
        "check_run_inputs (ship-gnc run, the launch, the direct run)": lambda: check_run_inputs(scenario),
    }
    for what, call in paths.items():
        with pytest.raises(ConfigError) as err:
            call()
        message = str(err.value)
        assert "\n" not in message and message.startswith(str(tmp_path / "map.geojson")), (what, message)
        assert f"features[{index}]" in err.value.key and "not classified" in err.value.problem, (what, message)
    # the report, given a bag that carries this map: refused by the same loader, and no
    # other land (guidance's markers) stands in for it
    (tmp_path / "ok").mkdir()
    good = _scenario(tmp_path / "ok", json.loads(MAP.read_text()))
    files = [f for f in _run_files(good) if f.role != "map"]
    files.append(type(files[0])("map", "map.geojson", json.dumps(_unclassified())))
    with pytest.raises(ConfigError) as err:
        load_run_files_scenario(files)
    assert str(err.value).startswith("bag: map/map.geojson: key 'features[") and "not classified" in str(err.value)
    harbour, refused = _run_map({}, files)
    assert harbour is None and refused is not None and "not classified" in refused


@pytest.fixture
def ok_dir(tmp_path):
    (tmp_path / "ok").mkdir()
    return tmp_path / "ok"


def test_every_consumer_sees_the_same_land(ok_dir):
    scenario = _scenario(ok_dir, json.loads(MAP.read_text()))
    stack = check_run_inputs(scenario)  # ship-gnc run: its judge's map
    judge = stack.mission.scenario.harbour
    guidance = build_mission({**stack.guidance}, "test").scenario.harbour  # as the node builds it
    loaded = load_scenario(scenario)
    check_map_digest(loaded, stack.guidance["map_sha256"])  # the launch's supervisor: accepted
    supervisor = loaded.harbour
    report, refused = _run_map({}, _run_files(scenario, judge.text))  # the report: the bag's files
    assert refused is None
    digests = {m.digest for m in (judge, guidance, supervisor, report)}
    assert len(digests) == 1 and len(next(iter(digests))) == 64
    for other in (guidance, supervisor, report):
        assert shapely.to_wkb(other.land) == shapely.to_wkb(judge.land)
        assert [shapely.to_wkb(q) for q in other.quays] == [shapely.to_wkb(q) for q in judge.quays]
        assert other.counts == judge.counts


def test_a_map_changed_after_the_check_is_refused_by_guidance_and_the_bag_keeps_the_checked_text(ok_dir):
    scenario = _scenario(ok_dir, json.loads(MAP.read_text()))
    stack = check_run_inputs(scenario)
    checked_text = stack.mission.scenario.harbour.text
    doc = json.loads(MAP.read_text())
    doc["features"] = [f for f in doc["features"] if "Luoto" not in str(f["properties"].get("name"))]
    (ok_dir / "map.geojson").write_text(json.dumps(doc))  # an islet gone after the run's check
    with pytest.raises(ConfigError) as err:
        build_mission({**stack.guidance}, "test")
    assert "not the one the run checked" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ConfigError):
        check_map_digest(load_scenario(scenario), stack.guidance["map_sha256"])  # the supervisor too
    # the map a bag carries is the text the loader read, not the file as it is now
    files = _run_files(scenario, checked_text)
    assert next(f.text for f in files if f.role == "map") == checked_text != (ok_dir / "map.geojson").read_text()
    # and the same land rules under another land_property are another map
    other = ok_dir / "other.yaml"
    other.write_text(scenario.read_text().replace("scenario:\n", "scenario:\n  land_property: landuse\n"
                                                  "  land_values: [land]\n", 1))
    (ok_dir / "map.geojson").write_text(checked_text)
    assert load_scenario(other).harbour.digest != load_scenario(scenario).harbour.digest
