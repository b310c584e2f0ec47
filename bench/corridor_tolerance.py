"""How far outside guidance's own corridor the hull stands in real runs: the evidence for
``constraints.corridor_hull_tolerance_m`` (ship_mpc/corridor_check.py, docs/safety.md).

Runs each scenario in config/scenarios in the direct simulator (the MPC's per-step rules,
in process), South Harbour also with measurement noise on several seeds and with the wind
and current of a rough day, and records, for every step that had a corridor, how far the
hull's furthest corner stood outside it (``corridor_check.hull_outside_m``; <= 0: inside).
Prints the largest value per run, the outcome, and the tolerance in force.

    .venv/bin/python bench/corridor_tolerance.py [--seeds N]
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import ship_mpc.corridor_check as corridor_check  # noqa: E402
from ship_gnc_common.stack_config import node_defaults  # noqa: E402
from ship_gnc_sim.direct import run_direct  # noqa: E402

SCENARIOS = ("south_harbour", "dogleg_channel", "open_water_step")
ROUGH = {"current": {"speed_mps": 0.3, "set_toward_deg": 90.0}, "wind": {"speed_mps": 12.0, "from_deg": 270.0}}


def measured(scenario: str, overrides: dict | None) -> tuple[float, int, str]:
    """(largest corner distance outside the corridor (m), steps with a corridor, outcome)."""
    worst, steps = [-float("inf")], [0]
    original = corridor_check.hull_outside_m

    def spy(*args, **kwargs):
        value = original(*args, **kwargs)
        worst[0] = max(worst[0], value)
        steps[0] += 1
        return value

    corridor_check.hull_outside_m = spy
    try:
        result = run_direct(scenario, overrides)
    finally:
        corridor_check.hull_outside_m = original
    return worst[0], steps[0], result.outcome


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4, help="noise seeds on South Harbour")
    args = ap.parse_args()
    mpc = node_defaults("mpc")
    tol_m, beams = mpc["constraints.corridor_hull_tolerance_m"], mpc["constraints.corridor_hull_tolerance_beams"]
    print(f"tolerance in force: {tol_m} m + {beams} beams (ferry: {tol_m + beams * 28.0:.0f} m)")
    cases: list[tuple[str, str, dict | None]] = [(s, "calm", None) for s in SCENARIOS]
    cases += [("south_harbour", f"noise seed {seed}", {"plant": {"noise.enabled": True, "seed": seed}})
              for seed in range(args.seeds)]
    cases.append(("south_harbour", "current 0.3 m/s, wind 12 m/s", {"disturbances": ROUGH}))
    overall = -float("inf")
    for scenario, label, overrides in cases:
        worst, steps, outcome = measured(scenario, overrides)
        overall = max(overall, worst)
        print(f"{scenario:16s} {label:30s} {steps:4d} corridor steps, hull at most {worst:7.2f} m outside "
              f"(<= 0: inside); {outcome}", flush=True)
    print(f"largest: {overall:.2f} m outside")


if __name__ == "__main__":
    main()
