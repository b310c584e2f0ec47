"""Self-contained bags: the scenario, map and vessel of the run are in the bag (the latched
``/guidance/run_files`` message, and MCAP attachments in the recorder's and direct's bags), so
``ship-gnc report`` gives every figure, hull clearance included, without the file that
``ship-gnc run`` writes beside the bag, for a bag of any recorder."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader

from ship_gnc_bag.bag_format import BagWriter, QosProfile, parse_qos_yaml
from ship_gnc_bag.report import RUN_INFO, build_report
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.run_files import RunFile, parse_run_files, run_files_text
from ship_gnc_model.vessel import load_vessel
from ship_gnc_sim.direct import run_direct

REPO = Path(__file__).resolve().parents[3]
FIGURES = ("min_hull_clearance_m", "saturated_share", "final_position_error_m", "energy_j", "waypoint_switches")
GLOBAL_TOPICS = ("/clock", "/diagnostics", "/tf", "/tf_static")  # not under a launch's namespace


@pytest.fixture(scope="module")
def direct_bag(tmp_path_factory) -> Path:
    """A short South Harbour run's bag (ends on its 300 s time limit), as ``ship-gnc run --direct`` writes it."""
    bag = tmp_path_factory.mktemp("direct") / "run" / "bag"
    run_direct("south_harbour", {"limits": {"time_s": 300.0}}, bag_dir=bag)
    return bag


def copy_bag(source: Path, target: Path, keep_topic=lambda topic: True, attachments: bool = False,
             namespaces: tuple[str, ...] = ("",)) -> Path:
    """The bag's channels and messages re-written as rosbag2's recorder writes them: the same
    schemas, QoS and hashes, no attachments (unless asked), no file beside it; once per
    namespace, the graph's relative topics under it as a launch with ``namespace:=`` names
    them (``/clock``, ``/diagnostics``, ``/tf`` stay global, written once)."""
    writer = BagWriter(target)
    with open(next(source.glob("*.mcap")), "rb") as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages():
            if not keep_topic(channel.topic):
                continue
            spaces = ("",) if channel.topic in GLOBAL_TOPICS else namespaces
            for topic in (f"{ns}{channel.topic}" for ns in spaces):
                writer.add_topic_as(topic, schema.name, schema.data.decode(),
                                    parse_qos_yaml(channel.metadata["offered_qos_profiles"]),
                                    channel.metadata["topic_type_hash"])
                writer.write(topic, message.data, message.log_time, message.publish_time)
        if attachments:
            stream.seek(0)
            for attachment in make_reader(stream).iter_attachments():
                writer.attach(attachment.name, attachment.media_type, attachment.data, attachment.log_time)
    writer.close()
    return target


def test_run_files_round_trip_and_damage_is_named():
    files = [RunFile("scenario", "s.yaml", "scenario: {name: x}\n"), RunFile("vessel", "v.yaml", "vessel: {}\n")]
    assert parse_run_files(run_files_text(files), "t") == files
    for bad in ("[1, 2]", "run_files: 3", "run_files: [{role: cargo, name: a, text: b}]",
                "run_files: [{role: map, name: 1, text: b}]"):
        with pytest.raises(ConfigError, match="run_files"):
            parse_run_files(bad, "t")


def test_the_bag_holds_the_run_files_as_a_latched_message_and_as_attachments(direct_bag):
    with open(next(direct_bag.glob("*.mcap")), "rb") as stream:
        reader = make_reader(stream)
        attachments = {a.name: a for a in reader.iter_attachments()}
        stream.seek(0)
        channel = next(c for c in make_reader(stream).get_summary().channels.values()
                       if c.topic == "/guidance/run_files")
    assert set(attachments) == {"scenario/south_harbour.yaml", "map/helsinki_south_harbour.geojson",
                                "vessel/ropax_ferry.yaml"}
    assert attachments["map/helsinki_south_harbour.geojson"].media_type == "application/geo+json"
    assert attachments["vessel/ropax_ferry.yaml"].data == (REPO / "config/vessels/ropax_ferry.yaml").read_bytes()
    assert parse_qos_yaml(channel.metadata["offered_qos_profiles"])[0].durability == "transient_local"


def test_report_without_the_side_file_gives_every_figure_of_the_run(direct_bag, tmp_path):
    with_side_file, _ = build_report(direct_bag)
    assert (direct_bag.parent / RUN_INFO).is_file()
    alone = copy_bag(direct_bag, tmp_path / "alone", attachments=True)  # no ship_gnc_run.yaml beside it
    report, series = build_report(alone)
    vessel = load_vessel(REPO / "config/vessels/ropax_ferry.yaml")
    assert (series["info"]["length_m"], series["info"]["beam_m"]) == (vessel.length_m, vessel.beam_m)
    for name in FIGURES:
        assert getattr(report, name) is not None, name
        assert getattr(report, name) == getattr(with_side_file, name), name
    assert 0.0 < report.min_hull_clearance_m < 5000.0  # measured against the map's land (offshore here)


def test_a_bag_like_rosbag2s_own_recorder_writes_it_gives_the_same_figures(direct_bag, tmp_path):
    """rosbag2 records topics only: no attachments, no /tf (no node publishes it on DDS)."""
    reference, _ = build_report(copy_bag(direct_bag, tmp_path / "ours", attachments=True))
    rosbag2_like = copy_bag(direct_bag, tmp_path / "rosbag2", keep_topic=lambda t: t not in ("/tf", "/tf_static"))
    with open(rosbag2_like / "rosbag2_0.mcap", "rb") as stream:
        assert not list(make_reader(stream).iter_attachments())
    report, _ = build_report(rosbag2_like)
    for name in FIGURES:
        assert getattr(report, name) == getattr(reference, name), name


def test_attachments_alone_give_the_vessel_and_a_damaged_run_files_text_loses_only_what_it_adds(direct_bag,
                                                                                                tmp_path):
    only_attachments = copy_bag(direct_bag, tmp_path / "attached", keep_topic=lambda t: t != "/guidance/run_files",
                                attachments=True)
    assert build_report(only_attachments)[0].min_hull_clearance_m is not None
    neither = copy_bag(direct_bag, tmp_path / "neither", keep_topic=lambda t: t != "/guidance/run_files")
    report, _ = build_report(neither)
    assert report.min_hull_clearance_m is None and report.final_position_error_m is not None
    damaged = tmp_path / "damaged"
    writer = BagWriter(damaged)
    writer.add_topic("/guidance/run_files", "std_msgs/msg/String", [QosProfile(durability="transient_local")])
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    writer.write("/guidance/run_files", serialize_message(String(data="run_files: [{role: vessel")), 0)
    writer.close()
    report, series = build_report(damaged)
    assert series["info"] == {} and report.messages_read == 1


def test_a_killed_recorders_bag_recovered_keeps_the_run_files(direct_bag, tmp_path):
    from ship_gnc_bag.recovery import recover

    source = next(direct_bag.glob("*.mcap"))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(source.read_bytes()[:-64])  # killed while closing: the summary cut, no footer
    count, scan = recover(cut, tmp_path / "recovered")
    assert scan.truncated and count > 0
    with open(tmp_path / "recovered" / "recovered_0.mcap", "rb") as stream:
        assert {a.name.split("/")[0] for a in make_reader(stream).iter_attachments()} == {"scenario", "map", "vessel"}
    assert build_report(tmp_path / "recovered")[0].min_hull_clearance_m is not None


def test_report_and_replay_find_a_run_recorded_in_a_namespace(direct_bag, tmp_path):
    """A launch with ``namespace:=ship1`` records ``/ship1/ship/ground_truth`` and so on: the
    report finds the run there by itself (or told), with every figure of the same run at the
    root; replay waits on that namespace's pose and ground truth."""
    from ship_gnc_bag.bag_read import BagError, load_for_replay
    from ship_gnc_bag.replay import waited_topics

    reference, _ = build_report(copy_bag(direct_bag, tmp_path / "root"))
    bag = copy_bag(direct_bag, tmp_path / "ship1", namespaces=("/ship1",))
    with open(next(bag.glob("*.mcap")), "rb") as stream:
        topics = {c.topic for c in make_reader(stream).get_summary().channels.values()}
    assert "/ship1/ship/ground_truth" in topics and "/ship/ground_truth" not in topics and "/diagnostics" in topics
    found, _ = build_report(bag)
    told, _ = build_report(bag, namespace="ship1")
    assert found.namespace == told.namespace == "/ship1" and reference.namespace == ""
    for name in (*FIGURES, "docked", "duration_s", "max_thrust", "final_heading_error_deg", "rejected_messages"):
        assert getattr(found, name) is not None, name
        assert getattr(found, name) == getattr(reference, name) == getattr(told, name), name
    with pytest.raises(BagError, match=r"no run in namespace '/ship2' \(the bag's run namespaces: '/ship1'\)"):
        build_report(bag, namespace="/ship2/")
    assert waited_topics(load_for_replay(bag)) == {"/ship1/ship/ground_truth", "/ship1/ship/pose"}
    assert waited_topics(load_for_replay(tmp_path / "root")) == {"/ship/ground_truth", "/ship/pose"}


def test_a_bag_with_runs_in_two_namespaces_asks_which_one(direct_bag, tmp_path):
    from ship_gnc_bag.bag_read import BagError, load_for_replay
    from ship_gnc_bag.replay import waited_topics

    reference, _ = build_report(direct_bag)
    bag = copy_bag(direct_bag, tmp_path / "two", keep_topic=lambda t: t != "/diagnostics",
                   namespaces=("/ship1", "/ship2"))
    with pytest.raises(BagError, match=r"runs in several namespaces \('/ship1', '/ship2'\); choose one with"):
        build_report(bag)
    with pytest.raises(BagError, match="several namespaces"):
        waited_topics(load_for_replay(bag))
    second, _ = build_report(bag, namespace="ship2")
    assert second.namespace == "/ship2" and second.min_hull_clearance_m == reference.min_hull_clearance_m
    assert second.final_position_error_m == reference.final_position_error_m
    assert waited_topics(load_for_replay(bag), "ship2") == {"/ship2/ship/ground_truth", "/ship2/ship/pose"}


def test_the_report_uses_the_bags_run_files_over_a_differing_file_beside_it(direct_bag, tmp_path, capsys):
    """``ship-gnc report`` on a bag judges with what the bag carries: a ``ship_gnc_run.yaml``
    beside it naming another vessel size, berth and docked tolerance (edited, or another run's)
    changes no figure, and the report says on stderr where the two differ."""
    import yaml

    alone = copy_bag(direct_bag, tmp_path / "run" / "bag", attachments=True)
    reference, reference_series = build_report(alone)
    capsys.readouterr()
    side = yaml.safe_load((direct_bag.parent / RUN_INFO).read_text())
    tampered = {**side, "length_m": 50.0, "beam_m": 5.0, "berth": [0.0, 0.0, 0.0], "docked_position_m": 1000.0,
                "scenario": "another"}
    (alone.parent / RUN_INFO).write_text(yaml.safe_dump(tampered))
    report, series = build_report(alone)
    err = capsys.readouterr().err
    for key in ("length_m", "beam_m", "berth", "docked_position_m", "scenario"):
        assert key in err and series["info"][key] == reference_series["info"][key], key
    assert "the bag's are used" in err
    for name in FIGURES + ("docked", "final_position_error_m"):
        assert getattr(report, name) == getattr(reference, name), name
    assert series["info"]["outcome"] == side["outcome"]  # what only the file beside it says is kept
