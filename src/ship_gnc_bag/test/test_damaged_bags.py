"""Damaged bags: ``report`` and ``replay`` share one damaged-file path (bag_read.records):
a clear one-line message and exit 2 for what cannot be read, bounded time, never a
traceback, and never a damaged message reported or republished.  The corpus is generated
here from a small bag written with BagWriter and the mcap library (tools/bag_corpus.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bag_corpus import bag_counts, build_bag_corpus, format_bag_counts, run_bag_corpus

SHIP_GNC = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "ship-gnc"
MIN_DAMAGED = 45


@pytest.mark.slow
def test_the_damaged_bag_corpus_is_handled_cleanly(tmp_path):
    results = run_bag_corpus(tmp_path)
    counts = bag_counts(results)
    print("\n" + format_bag_counts(counts))
    assert counts["damaged"] >= MIN_DAMAGED
    wrong = [f"{case.name}: {problems}" for case, _, problems in results if problems]
    assert not wrong, "\n".join(wrong)
    # the damage is seen, not just survived: every bit flip inside the data is caught by a
    # CRC, so replay refuses most of the corpus and the report names what it skipped
    refused = sum(answer["replay"]["outcome"] == "refused" for case, answer, _ in results if case.damaged)
    assert refused >= 0.8 * counts["damaged"]
    flagged = [a["report"] for c, a, _ in results if c.damaged and c.derived and a["report"]["outcome"] == "reported"
               and a["report"]["read"] < 240]
    assert flagged and all(r["flagged"] and r["message"] for r in flagged)


def _ship_gnc(domain: int, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(domain)}
    return subprocess.run([str(SHIP_GNC), *args], capture_output=True, text=True, timeout=120, env=env)


@pytest.mark.graph
def test_the_real_commands_on_damaged_bags(tmp_path, leased_domain):
    cases, _ = build_bag_corpus(tmp_path)
    by_name = {c.name: tmp_path / c.path for c in cases}
    flipped = next(tmp_path / c.path for c in cases if c.name.startswith("bit 3 flipped"))
    for name, path in (("bit flipped", flipped), ("truncated", by_name["truncated at 50.0%"]),
                       ("garbage", by_name["garbage"]), ("empty", by_name["empty"]),
                       ("late stamp", by_name["a log time 30 years after the others"]),
                       ("unknown type", by_name["foreign: an unknown ROS type"])):
        started = time.monotonic()
        done = _ship_gnc(leased_domain, "replay", str(path))
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1 and str(path.name) in lines[0], (name, done.stderr)
        assert "Traceback" not in done.stdout + done.stderr and time.monotonic() - started < 60.0
    for name, path in (("garbage", by_name["garbage"]), ("empty", by_name["empty"]),
                       ("foreign", by_name["foreign: JSON messages"])):
        done = _ship_gnc(leased_domain, "report", str(path))
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1 and path.name in lines[0], (name, done.stderr)
        assert "Traceback" not in done.stdout + done.stderr
    # what is readable is reported, and the exit code says partial
    done = _ship_gnc(leased_domain, "report", str(flipped))
    assert done.returncode == 2 and "DAMAGED" in done.stdout and "CRC" in done.stdout.replace("crc", "CRC")
    assert len(done.stderr.strip().splitlines()) == 1 and flipped.name in done.stderr
    assert "Traceback" not in done.stdout + done.stderr
    done = _ship_gnc(leased_domain, "replay", str(tmp_path / "pristine"), "--rate", "1000")
    assert done.returncode == 0 and "replayed 240 messages" in done.stdout, done.stderr
    done = _ship_gnc(leased_domain, "replay", str(tmp_path / "pristine"), "--rate", "0")
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1 and "rate" in done.stderr
