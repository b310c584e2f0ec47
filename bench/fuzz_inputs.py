"""Benchmark: fuzz every subscription of the running control graph, 2000 messages per topic at 1 kHz.

The graph is plant (lockstep), guidance, navigation and MPC for South Harbour, as
``ship-gnc run`` configures them.  Each input topic, found by discovery, gets a seeded case
of random messages (NaN, inf, 1e308, huge and negative stamps, stamps 1000 s ahead, wrong
frames and sizes, and valid messages with one wild field); after each case the bench counts
crashes, non-finite outputs of any node, stalls (no command answering a real step within
3 s of wall time), thrust outside the vessel's limits and missions the fuzzed messages ended
(aborted or docked), beside the targets (all 0).
Run: make bench  (or .venv/bin/python bench/fuzz_inputs.py [--count N] [--rate HZ] [--seed S])
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from ship_gnc_bringup.harness import Graph

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))  # the fuzzer is a tool, not product code
from input_fuzz import FuzzCampaign, start_fuzz_graph  # noqa: E402


def _arg(name: str, default: float) -> float:
    return float(sys.argv[sys.argv.index(name) + 1]) if name in sys.argv else default


def main() -> None:
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    count, rate, seed = int(_arg("--count", 2000)), _arg("--rate", 1000.0), int(_arg("--seed", 0))
    with Graph() as graph:
        limits = start_fuzz_graph(graph)
        campaign = FuzzCampaign(graph, limits, seed=seed, count=count, rate_hz=rate)
        started = time.monotonic()
        campaign.run()
        wall = time.monotonic() - started
    print(f"fuzz: {count} messages per input topic at {rate:g} Hz, seed {seed}, {wall:.1f} s wall")
    for result in campaign.results:
        print("  " + result.line())
    if campaign.not_fuzzed:
        print(f"  NOT FUZZED (no generator for the type): {campaign.not_fuzzed}")
    totals = campaign.totals()
    excess = ", ".join(f"{t} {v:.2%}" for t, v in sorted(campaign.max_excess.items()))
    print(f"  totals: {totals}  (target: 0 crashes, 0 non-finite outputs, 0 stalls, thrust within limits, "
          f"0 missions ended); largest share over a thrust bound: {excess}")


if __name__ == "__main__":
    main()
