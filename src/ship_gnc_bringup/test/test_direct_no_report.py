"""``ship-gnc run --direct --no-report`` (issue 18, item 6): like the graph run, the bag is
written and the command ends without a report or figures (``--direct`` ignored the flag)."""

from __future__ import annotations

import pytest

from gnc_testkit import ship_gnc
from ship_gnc_bag.bag_read import read_bag

pytestmark = pytest.mark.graph  # starts processes


def test_direct_with_no_report_writes_the_bag_and_no_report(tmp_path):
    out = tmp_path / "run"
    result = ship_gnc("run", "open_water_step", "--direct", "--no-report", "--out", str(out))
    assert result.returncode in (0, 1), result.stdout[-2000:] + result.stderr
    assert "outcome:" in result.stdout and f"bag: {out / 'bag'}" in result.stdout
    assert not (out / "report.json").exists() and not list(out.glob("*.png"))
    assert "figure:" not in result.stdout and "Traceback" not in result.stdout + result.stderr
    assert (out / "bag" / "metadata.yaml").is_file()
    assert sum(1 for _ in read_bag(out / "bag", topics={"/ship/ground_truth"})) > 10
    with_report = ship_gnc("run", "open_water_step", "--direct", "--out", str(tmp_path / "reported"))
    assert with_report.returncode == result.returncode  # the same run, with its report this time
    assert (tmp_path / "reported" / "report.json").is_file() and "figure:" in with_report.stdout
