"""Benchmark (issue 17): the MPC's plan against the motion flown, from a run's bag.

For every solved step k, ``mpc/predicted_path`` pose j against ``ship/ground_truth`` at the
pose's own stamp (``t_k + (j + 1) Ts``; a bag from before issue 17 stamps every pose ``t_k``,
and then that time is taken, Ts from the plans' spacing): the centre's distance, median and 95th percentile
per look-ahead time, over all steps and over the steps where the ship turns (heading
changing by more than ``TURN_DEG`` over the 50 s ahead).  Targets (calm docking): median
<= 1.5 m at 30 s and <= 3 m at 50 s; p95 <= 8 m at 50 s where the ship turns.

Run: .venv/bin/python bench/plan_vs_flown.py BAG_DIR [BAG_DIR ...]
     (a bag of ``ship-gnc run south_harbour --direct --out DIR``: DIR/bag)
"""

from __future__ import annotations

import math
import sys

import numpy as np

from ship_gnc_bag.bag_read import read_bag
from ship_gnc_common import ros_conversions as conv

AHEAD_S = (10.0, 30.0, 50.0)
TURN_DEG = 10.0  # heading change over the 50 s ahead that counts as a turn
TARGETS = {30.0: ("median", 1.5), 50.0: ("median", 3.0)}
TURN_TARGET = (50.0, 8.0)  # p95 where the ship turns


def errors(bag: str) -> tuple[dict[float, list[float]], dict[float, list[float]]]:
    """Per look-ahead time: the plan's centre errors (m) over all steps, and over turning steps."""
    truth: dict[int, np.ndarray] = {}
    plans: list[list[tuple[int, np.ndarray]]] = []
    for topic, _, msg in read_bag(bag, topics={"/ship/ground_truth", "/mpc/predicted_path"}):
        if topic == "/ship/ground_truth":
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            truth[conv.stamp_to_ns(msg.header.stamp)] = np.array(
                [p.y, p.x, 0.5 * math.pi - 2.0 * math.atan2(q.z, q.w)])
        else:
            plans.append((conv.stamp_to_ns(msg.header.stamp),
                          [(conv.stamp_to_ns(p.header.stamp), conv.pose_from_msg(p)) for p in msg.poses]))
    every = {a: [] for a in AHEAD_S}
    turning = {a: [] for a in AHEAD_S}
    starts = sorted({s for s, _ in plans})
    ts_ns = min((b - a for a, b in zip(starts, starts[1:]) if b > a), default=0)
    for start, plan in plans:
        if not plan or start not in truth:
            continue
        if all(stamp == start for stamp, _ in plan):  # a bag from before issue 17: poses stamped t_k
            plan = [(start + (j + 1) * ts_ns, pose) for j, (_, pose) in enumerate(plan)]
        psi0 = truth[start][2]
        ahead50 = truth.get(start + round(50e9))
        turns = ahead50 is not None and abs(math.remainder(ahead50[2] - psi0, 2 * math.pi)) > math.radians(TURN_DEG)
        for stamp, pose in plan:
            ahead = round((stamp - start) / 1e9, 6)
            if ahead in every and stamp in truth:
                e = float(np.hypot(*(pose[:2] - truth[stamp][:2])))
                every[ahead].append(e)
                if turns:
                    turning[ahead].append(e)
    return every, turning


def main() -> None:
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    for bag in sys.argv[1:]:
        every, turning = errors(bag)
        print(bag)
        for a in AHEAD_S:
            e, t = np.array(every[a]), np.array(turning[a])
            if not e.size:
                print(f"  {a:4.0f} s: no plans reach this far")
                continue
            turn = f"turning: median {np.median(t):6.2f} m  p95 {np.percentile(t, 95):6.2f} m  ({t.size})" \
                if t.size else "turning: none"
            print(f"  {a:4.0f} s ahead: median {np.median(e):6.2f} m  p95 {np.percentile(e, 95):6.2f} m  "
                  f"({e.size} plans)   {turn}")
        verdicts = []
        for a, (_, limit) in TARGETS.items():
            if every[a]:
                verdicts.append(f"median at {a:.0f} s {np.median(every[a]):.2f} <= {limit} m: "
                                f"{'yes' if np.median(every[a]) <= limit else 'NO'}")
        a, limit = TURN_TARGET
        if turning[a]:
            p95 = np.percentile(turning[a], 95)
            verdicts.append(f"turning p95 at {a:.0f} s {p95:.2f} <= {limit} m: {'yes' if p95 <= limit else 'NO'}")
        print("  targets: " + "; ".join(verdicts))


if __name__ == "__main__":
    main()
