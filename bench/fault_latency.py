"""Benchmark: how fast `ship-gnc run` names a frozen or killed node, and how fast it exits.

Starts South Harbour at 100x real time with ``--no-report``, sends SIGSTOP (a freeze) or
SIGKILL (a death) to one node once the run steps, and measures from the signal to the
outcome line and to the exit, beside the targets: a frozen node named within
max(2 control steps, 3 s) of wall time, the outcome line within 1 s of a death, the exit
within 2 s of it with ``--no-report``.
Run: make bench  (or .venv/bin/python bench/fault_latency.py [--runs N])
"""

from __future__ import annotations

import os
import signal
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))  # the fault injector is a tool
from fault_run import FaultRun  # noqa: E402

CASES = (("mpc", signal.SIGSTOP), ("plant", signal.SIGSTOP), ("guidance", signal.SIGSTOP),
         ("mpc", signal.SIGKILL), ("navigation", signal.SIGKILL))


def one(node: str, sig: signal.Signals) -> tuple[int, float, float]:
    """(exit code, s to the outcome line, s to the exit) after ``sig`` to ``node``."""
    with tempfile.TemporaryDirectory() as tmp:
        run = FaultRun(["south_harbour", "--out", f"{tmp}/run", "--real-time", "100", "--no-report"])
        try:
            run.wait_for_line("graph connected", 120.0)
            run.wait_for_line("to berth", 60.0)
            sent = run.signal_node(node, sig)
            code = run.wait(60.0)
        finally:
            run.kill()
    return code, run.line_time("outcome:") - sent, run.exited_at - sent


def main() -> None:
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    runs = int(sys.argv[sys.argv.index("--runs") + 1]) if "--runs" in sys.argv else 1
    print("fault -> outcome line / exit (targets: frozen named <= 3 s; death: line <= 1 s, exit <= 2 s)")
    for node, sig in CASES:
        for _ in range(runs):
            code, line_s, exit_s = one(node, sig)
            print(f"  {sig.name:<7} {node:<10}: exit {code}, outcome line after {line_s:5.2f} s, "
                  f"exit after {exit_s:5.2f} s")


if __name__ == "__main__":
    main()
