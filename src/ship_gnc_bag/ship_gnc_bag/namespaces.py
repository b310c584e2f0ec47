"""Which namespace a bag's run is in (no rclpy): ``ship-gnc report`` and ``replay`` of a bag
recorded from ``ros2 launch ... namespace:=ship1``, whose topics are ``/ship1/ship/...``.

The graph's topics are relative (``ship_gnc_common.topics``): in a namespace ``NS`` they are
``/NS/ship/ground_truth`` and so on, while ``/clock``, ``/diagnostics``, ``/tf`` and
``/tf_static`` stay global.  A run is found by its ground truth: the namespaces a bag holds
are those with a ``<ns>/ship/ground_truth`` topic (``""`` for the root).  One such namespace
is the run's; with several (two ships in one bag) the caller names one, else it is a
:class:`~ship_gnc_bag.bag_read.BagError` that lists them.
"""

from __future__ import annotations

from collections.abc import Iterable

from ship_gnc_bag.bag_read import BagError

RUN_TOPIC = "ship/ground_truth"  # every run's bag has it; it names the run's namespace


def normalize(namespace: str) -> str:
    """``"ship1"``, ``"/ship1/"`` -> ``"/ship1"``; ``""`` or ``"/"`` -> ``""`` (the root)."""
    parts = [p for p in namespace.strip().split("/") if p]
    return "/" + "/".join(parts) if parts else ""


def split_topic(topic: str, relative: Iterable[str]) -> tuple[str, str] | None:
    """``(namespace, relative name)`` when ``topic`` is one of the ``relative`` names (e.g.
    ``ship/pose``) under some namespace, else None: ``/ship1/ship/pose`` -> ``("/ship1",
    "ship/pose")``, ``/ship/pose`` -> ``("", "ship/pose")``."""
    for name in relative:
        suffix = "/" + name
        if topic.endswith(suffix):
            namespace = topic[: -len(suffix)]
            if namespace == "" or namespace.startswith("/"):
                return namespace, name
    return None


def run_namespaces(topics: Iterable[str]) -> list[str]:
    """The namespaces in which ``topics`` hold a run (its ground truth), sorted."""
    found = {split_topic(t, (RUN_TOPIC,)) for t in topics}
    return sorted(ns for ns, _ in filter(None, found))


def choose_namespace(topics: Iterable[str], requested: str | None, bag: object) -> str:
    """The run's namespace among ``topics``: ``requested`` (checked to hold a run) or the one
    the bag holds; ``""`` when it holds none (a foreign bag: its figures stay empty)."""
    found = run_namespaces(topics)
    shown = ", ".join(repr(ns or "/") for ns in found) or "none"
    if requested is not None:
        namespace = normalize(requested)
        if namespace not in found:
            raise BagError(f"{bag}: no run in namespace {namespace or '/'!r} (the bag's run namespaces: {shown})")
        return namespace
    if len(found) > 1:
        raise BagError(f"{bag}: runs in several namespaces ({shown}); choose one with --namespace")
    return found[0] if found else ""
