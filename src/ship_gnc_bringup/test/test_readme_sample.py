"""The README sample check (tools/readme_sample.py) can fail: a wrong docking time, a wrong
field and lines out of order are each refused.  The check itself runs on the demo's command in
test_docking_run.py (``test_the_readme_sample_is_what_make_demo_prints``), on the run the other
South Harbour tests read, so the suite docks South Harbour once."""

from __future__ import annotations

from readme_sample import check_sample


def test_the_shape_check_can_fail():
    sample = ["outcome: docked; 4390 s simulated in 9.4 s wall (x442), start-up 5.2 s", "  docked : True"]
    check_sample(sample, ["x", "outcome: docked; 4390 s simulated in 52.8 s wall (x83), start-up 17.8 s",
                          "  docked : True"])
    for wrong in (["outcome: docked; 4170 s simulated in 9.4 s wall (x442), start-up 5.2 s", "  docked : True"],
                  ["outcome: docked; 4390 s simulated in 9.4 s wall (x442), start-up 5.2 s", "  docked : False"],
                  ["  docked : True", "outcome: docked; 4390 s simulated in 9.4 s wall (x442), start-up 5.2 s"]):
        try:
            check_sample(sample, wrong)
        except AssertionError:
            continue
        raise AssertionError(f"accepted {wrong}")
