"""``ship-gnc run --wait-for-recorder NODE``: another recorder (``ros2 bag record``) gets every
step from t = 0, as the ship-gnc recorder does (pure: no graph; the run itself with rosbag2 is
in interop/test_bags_and_frames.py)."""

from __future__ import annotations

from types import SimpleNamespace

from ship_gnc_bringup.cli import RECORDED_BEFORE_START, _not_subscribed, main


class FakeGraphView:
    """``get_subscriptions_info_by_topic`` of a probe that sees ``subscribed`` {topic: [node names]}."""

    def __init__(self, subscribed: dict[str, list[str]]) -> None:
        self.subscribed = subscribed

    def get_subscriptions_info_by_topic(self, topic: str) -> list:
        return [SimpleNamespace(node_name=name) for name in self.subscribed.get(topic, [])]


def test_a_recorder_is_waited_for_until_it_subscribes_every_per_step_topic():
    every = {topic: ["recorder", "rosbag2_recorder"] for topic in RECORDED_BEFORE_START}
    assert _not_subscribed(FakeGraphView(every), "rosbag2_recorder") == []
    late = {**every, "/mpc/thrust_need": ["recorder"], "/clock": []}
    assert _not_subscribed(FakeGraphView(late), "rosbag2_recorder") == ["/mpc/thrust_need", "/clock"]
    assert _not_subscribed(FakeGraphView(every), "other") == list(RECORDED_BEFORE_START)


def test_it_is_refused_where_the_plant_does_not_wait(capsys):
    for mode in (["--real-time", "10"], ["--direct"]):
        assert main(["run", "open_water_step", *mode, "--wait-for-recorder", "rosbag2_recorder"]) == 2
        said = capsys.readouterr().err
        assert "--wait-for-recorder" in said and "lockstep graph runs only" in said, said
