"""The README's sample block (``make demo``'s output) and the check that a run printed it:
every line of the block (``...`` stands for the progress lines left out) must have a line of
the same shape in the output, in the same order (numbers and the run directory may differ),
and what a lockstep run decides must be equal: the route line, the outcome and docking time,
the hull clearance, the waypoint switches, the node exit codes and the report's fields.
(Test support, not product code: tests/test_readme_sample.py checks the check can fail;
test_docking_run.py runs it on the demo's command.)
"""

from __future__ import annotations

import ast
import re

from gnc_testkit import REPO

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
