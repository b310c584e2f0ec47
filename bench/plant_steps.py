"""Benchmark: plant integration steps per second, and lockstep control steps per second.

Figures, all measured in this run:
  1. RK4 steps/s of the plant's float hot path (PlantSimulator.advance: rk4_step_floats on
     lists), against the same model driven through the ndarray API (ShipModel.derivative +
     rk4_step on arrays) as the baseline, i.e. what array overhead would cost;
  2. lockstep control steps/s of the plant node as a separate process, answered by an
     in-process commander through DDS (one round trip per step), and its sim/wall ratio.
Run: make bench   (or .venv/bin/python bench/plant_steps.py)
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_common.integrators import rk4_step  # noqa: E402
from ship_gnc_model.dynamics import Environment, ShipModel  # noqa: E402
from ship_gnc_model.vessel import load_vessel  # noqa: E402
from ship_plant.simulator import PlantSimulator  # noqa: E402


def integration_rates(steps: int = 20_000) -> tuple[float, float]:
    """(float path, numpy baseline) RK4 steps per second."""
    vessel = load_vessel(REPO / "config" / "vessels" / "ropax_ferry.yaml")
    model = ShipModel(vessel)
    command = np.array([2e6, 2e5, 1e8])
    sim = PlantSimulator(model, 0.1, np.zeros(9))
    start = time.perf_counter()
    sim.advance(command, steps * 0.1)
    fast = steps / (time.perf_counter() - start)
    env, x = Environment(), np.zeros(9)
    start = time.perf_counter()
    for _ in range(steps // 4):
        x = rk4_step(lambda y: model.derivative(y, command, env), x, 0.1)
    slow = (steps // 4) / (time.perf_counter() - start)
    return fast, slow


def lockstep_rate(steps: int = 200) -> tuple[float, float]:
    """(control steps per wall second, sim seconds per wall second) of the plant node."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped

    from ship_gnc_bringup.harness import Graph, NodeSpec
    from ship_gnc_common import ros_conversions as conv

    with Graph() as graph:
        graph.start(NodeSpec("ship_plant", "plant_node", name="plant",
                             params_files=[REPO / "config" / "ship_gnc.yaml"]))
        node = graph.probe.node
        pub = node.create_publisher(WrenchStamped, "/ship/thrust_cmd", 10)
        stamps: list[int] = []
        times: list[float] = []

        def answer(msg: PoseStamped) -> None:
            stamp = conv.stamp_to_ns(msg.header.stamp)
            if stamps and stamp == stamps[-1]:
                return
            stamps.append(stamp)
            times.append(time.perf_counter())
            pub.publish(conv.wrench_to_msg(np.array([2e6, 0.0, 0.0]), stamp, "base_link"))

        node.create_subscription(PoseStamped, "/ship/pose", answer, 10)
        graph.wait_until(lambda: len(stamps) > steps + 10, 120.0, f"{steps} lockstep steps")
    wall = times[steps + 10] - times[10]  # skip discovery and the first steps
    sim = (stamps[steps + 10] - stamps[10]) / 1e9
    return steps / wall, sim / wall


def main() -> None:
    fast, slow = integration_rates()
    print("plant integration (ropax_ferry, RK4, dt 0.1 s)")
    print(f"  float hot path   : {fast:10.0f} RK4 steps/s ({1e6 / fast:.1f} us/step)")
    print(f"  ndarray API      : {slow:10.0f} RK4 steps/s ({1e6 / slow:.1f} us/step)")
    print(f"  speed-up         : {fast / slow:10.1f} x")
    rate, rtf = lockstep_rate()
    print("plant node, lockstep, step 10 s sim = 100 RK4 steps, one DDS round trip per step")
    print(f"  control steps/s  : {rate:10.1f} ({1e3 / rate:.2f} ms/step)")
    print(f"  real-time factor : {rtf:10.0f} sim s per wall s")


if __name__ == "__main__":
    main()
