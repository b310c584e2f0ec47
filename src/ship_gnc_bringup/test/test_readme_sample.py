"""The README's sample output is what ``make demo`` prints.

The test runs the demo's command (``ship-gnc run south_harbour``, the graph of five processes,
as ``make demo`` runs it), prints its output, and checks the README block line by line against
it: every line of the block (``...`` stands for the progress lines left out) must have a line
of the same shape in the output, in the same order (numbers and the run directory may differ),
and what a lockstep run decides must be equal: the route line, the outcome and docking time,
the hull clearance, the waypoint switches, the node exit codes and the report's fields.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from gnc_testkit import REPO  # noqa: E402

pytestmark = pytest.mark.graph  # runs the demo's command: a real graph
SHIP_GNC = Path(sys.prefix) / "bin" / "ship-gnc"
MARKER = "<!-- sample: make demo -->"
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[+-]?\d+)?")
RUN_DIR = re.compile(r"(?:runs|/\S*?)/demo_south_harbour_\d{8}_\d{6}|/\S+/demo")
# what a lockstep run decides (the same every run): these lines must match to the character
# (duration_s and the final error depend on where the run stops after docking)
EXACT = ("scenario 'south_harbour'", "  docked ", "  time_to_dock_s", "  min_hull_clearance_m", "  waypoint_switches",
         "  max_thrust", "node exit codes")


def readme_sample() -> list[str]:
    text = (REPO / "README.md").read_text()
    assert MARKER in text, "README.md has no sample block"
    block = text.split(MARKER, 1)[1].split("```", 2)[1]
    return [line for line in block.splitlines() if line.strip()]


def shape(line: str) -> str:
    """The line with the run directory and every number replaced: its structure and words."""
    return " ".join(NUMBER.sub("#", RUN_DIR.sub("RUN", line)).split())  # padding follows the numbers


def normalised(line: str) -> str:
    return RUN_DIR.sub("RUN", line).rstrip()


def same_shape(line: str, printed: str) -> bool:
    """Whether ``printed`` is the sample ``line``'s line (a dict's keys come in arrival order)."""
    if line.startswith("  rejected_messages"):
        return printed.startswith("  rejected_messages")
    return shape(printed) == shape(line)


def check_sample(sample: list[str], output: list[str]) -> None:
    """Each sample line in order has an output line of its shape (``...``: any lines); EXACT lines equal."""
    position = 0
    for line in sample:
        if line.strip() == "...":
            continue
        while position < len(output) and not same_shape(line, output[position]):
            position += 1
        assert position < len(output), f"README line not printed by make demo (in this order): {line!r}"
        if line.startswith(EXACT):
            assert normalised(output[position]) == normalised(line), (line, output[position])
        if line.startswith("  rejected_messages"):  # a dict in the order the counts arrived
            # the same nodes; the counts are the machine's (a late answer to a re-sent step on a
            # loaded machine is a rejected_wrong_step: the sample run had one)
            assert set(ast.literal_eval(output[position].split(":", 1)[1].strip())) == \
                set(ast.literal_eval(line.split(":", 1)[1].strip())), (line, output[position])
        if line.startswith("outcome:"):
            assert output[position].split(";")[0] == line.split(";")[0], (line, output[position])
            assert output[position].split(" s simulated")[0] == line.split(" s simulated")[0]
        position += 1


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


def test_the_readme_sample_is_what_make_demo_prints(tmp_path):
    out = tmp_path / "demo_south_harbour_20000101_000000"
    done = subprocess.run([str(SHIP_GNC), "run", "south_harbour", "--out", str(out)], capture_output=True, text=True,
                          timeout=1800)
    print(done.stdout)  # the sample, as this run printed it
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    check_sample(readme_sample(), done.stdout.splitlines())
