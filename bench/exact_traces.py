"""Record the direct simulator's traces of a fixed set of runs, or compare them with a recording.

For exact speed-ups (issue 10): a change that must not alter behaviour is checked by recording
these runs with the code before it and comparing with the code after it. Ground truth, commands,
waypoint switches, speeds, stamps and outcomes must be equal (``==``, not to a tolerance).
The runs: South Harbour calm; with noise, a 0.5 m/s current and the estimator; with the current
only; with noise, the estimator and a 15 m/s wind (the Python RK4 path); abeam of a 20 m/s wind
(an abort); dogleg_channel; open_water_step.

Run:  .venv/bin/python bench/exact_traces.py record BEFORE.pkl   (with the old code installed)
      .venv/bin/python bench/exact_traces.py compare BEFORE.pkl  (exit code 1 on any difference)
"""

from __future__ import annotations

import pickle
import sys
import tempfile
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from ship_gnc_run.stack import stack_parameters
from ship_gnc_sim.direct import DirectSimulator, merged_scenario_file

NOISE_ESTIMATOR = {"noise": {"enabled": True}}
CASES: dict[str, tuple[str, dict | None]] = {
    "calm": ("south_harbour", None),
    "noise_current_estimator": ("south_harbour", {
        "disturbances": {**NOISE_ESTIMATOR, "current": {"speed_mps": 0.5, "set_toward_deg": 90.0}},
        "navigation": {"estimator.enabled": True}}),
    "current": ("south_harbour", {"disturbances": {"current": {"speed_mps": 0.5, "set_toward_deg": 90.0}}}),
    "wind_noise_estimator": ("south_harbour", {
        "disturbances": {**NOISE_ESTIMATOR, "wind": {"speed_mps": 15.0, "from_deg": 45.0}},
        "navigation": {"estimator.enabled": True}}),
    "wind_abeam": ("south_harbour", {"disturbances": {"wind": {"speed_mps": 20.0, "from_deg": 90.0}}}),
    "dogleg": ("dogleg_channel", None),
    "open_water": ("open_water_step", None),
}


def traces(scenario: str, overrides: dict | None) -> dict[str, list]:
    """One run's series (plain lists, so that a pickle compares across numpy versions)."""
    with tempfile.TemporaryDirectory() as work:
        path, extra = merged_scenario_file(scenario, overrides, Path(work))
        if extra:
            raise ValueError(f"{scenario}: node-parameter overrides are not recorded here: {sorted(extra)}")
        sim = DirectSimulator(stack_parameters(path))
        with threadpool_limits(limits=1, user_api="blas"):
            sim.run()
    tr = sim.trace
    return {"t_s": list(tr.t_s), "truth": list(tr.truth), "speed_mps": [tuple(map(float, s)) for s in tr.speed_mps],
            "command": [np.asarray(c).tolist() for c in tr.command], "command_t_s": list(tr.command_t_s),
            "switches": list(tr.switches), "outcome": [sim.outcome()]}


def main() -> int:
    if len(sys.argv) != 3 or sys.argv[1] not in ("record", "compare"):
        print(__doc__)
        return 2
    mode, file = sys.argv[1], Path(sys.argv[2])
    runs = {name: traces(*case) for name, case in CASES.items()}
    if mode == "record":
        file.write_bytes(pickle.dumps(runs))
        for name, run in runs.items():
            print(f"{name:26s} {len(run['truth']):4d} steps, {len(run['switches'])} switches, {run['outcome'][0][0]}")
        return 0
    recorded = pickle.loads(file.read_bytes())
    differ = [f"{name}.{key}" for name in CASES for key in runs[name]
              if recorded.get(name, {}).get(key) != runs[name][key]]
    print("bit-identical: " + ", ".join(CASES) if not differ else "DIFFERENT: " + ", ".join(differ))
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
