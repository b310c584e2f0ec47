"""The namespace of a bag's run (``ship_gnc_bag.namespaces``): topic names only, no bag."""

from __future__ import annotations

import pytest

from ship_gnc_bag.bag_read import BagError
from ship_gnc_bag.namespaces import choose_namespace, normalize, run_namespaces, split_topic

RELATIVE = ("ship/ground_truth", "ship/pose")


@pytest.mark.parametrize(("given", "expected"), [("ship1", "/ship1"), ("/ship1/", "/ship1"), ("/", ""), ("", ""),
                                                 (" a/b ", "/a/b")])
def test_normalize(given, expected):
    assert normalize(given) == expected


@pytest.mark.parametrize(("topic", "expected"), [
    ("/ship/pose", ("", "ship/pose")),
    ("/ship1/ship/pose", ("/ship1", "ship/pose")),
    ("/fleet/a/ship/ground_truth", ("/fleet/a", "ship/ground_truth")),
    ("/myship/pose", None),  # "ship/pose" must be a whole name after a slash
    ("ship/pose", None),  # not a full topic name
    ("/diagnostics", None),
])
def test_split_topic(topic, expected):
    assert split_topic(topic, RELATIVE) == expected


def test_the_run_namespace_is_the_one_with_a_ground_truth():
    topics = ["/clock", "/diagnostics", "/ship1/ship/ground_truth", "/ship1/ship/pose", "/other/ship/pose"]
    assert run_namespaces(topics) == ["/ship1"]
    assert choose_namespace(topics, None, "b") == "/ship1"
    assert choose_namespace(topics, "ship1", "b") == "/ship1"
    assert choose_namespace(["/ship/ground_truth"], None, "b") == ""
    assert choose_namespace(["/diagnostics"], None, "b") == ""  # a foreign bag: no run anywhere
    with pytest.raises(BagError, match=r"b: no run in namespace '/other' \(the bag's run namespaces: '/ship1'\)"):
        choose_namespace(topics, "other", "b")
    two = ["/ship/ground_truth", "/ship2/ship/ground_truth"]
    with pytest.raises(BagError, match=r"b: runs in several namespaces \('/', '/ship2'\); choose one with --namespace"):
        choose_namespace(two, None, "b")
    assert choose_namespace(two, "/", "b") == ""
