"""What acceleration limits cost (issue #21 item 2): T2 with waiting among 6 moving cubes on the
built-in arm and the UR5 as shipped, each random query planned with the paper's uniform timing
and with rest-to-rest motions under acceleration limits, smoothed both times.

    nice python benches/acceleration.py [--arms arm,ur5] [--queries 20] [--acceleration 2.0] [--out docs/results]

Per arm: --queries random pairs of roadmap vertices (benches/robots.py `problems`), 6 cubes of
8 cm at 0.3 m/s drawn per query (as benches/online.py's smoothing case), the plan made twice:
``acceleration=None`` and ``acceleration=A`` (every joint, rad/s^2). Reported: solved counts,
median ratios (limited / uniform) of arrival time and of planning time, the largest joint
acceleration reached against the limit, and an independent re-check of every limited plan
among its cubes at its own rest-to-rest times (tests/independent.py: own profile, own
kinematics, python-fcl). Writes acceleration.csv and acceleration.md into --out.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from typing import Any, Dict, List

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))
sys.path.insert(0, HERE)

import morseplan as mp  # noqa: E402
from common import machine  # noqa: E402
from online import CASES, built_in, mesh_arm  # noqa: E402


def arm_case(case: str, queries: int, acceleration: float, seed: int = 1) -> List[Dict[str, Any]]:
    from independent import SpaceTimeChecker
    from robots import problems

    count, samples = CASES[case]
    planner, _, (scene, robot, bounds) = mesh_arm(seed, count, samples) if case == "ur5" else built_in(case, seed, count)
    rm = planner.roadmap
    checker = SpaceTimeChecker(scene, robot, rm.space["weights"], rm.space["resolution"])
    body = mp.Robot.free_box((0.08, 0.08, 0.08), name="cube")
    acc = np.full(rm.dof, acceleration)
    rows = []
    for k, (start, goal) in enumerate(problems(rm, queries, seed=11)):
        p = mp.RecoveryPlanner(rm, start, goal)
        cubes = mp.MovingObstacles.random(rm, 6, seed=100 + k, speed=0.3, body=body, avoid=start, bounds=bounds)
        t0 = time.perf_counter()
        plain = p.plan(cubes)
        t1 = time.perf_counter()
        limited = p.plan(cubes, acceleration=acc)
        t2 = time.perf_counter()
        row: Dict[str, Any] = {"case": case, "query": k, "uniform_solved": int(plain.success), "limited_solved": int(limited.success), "uniform_ms": 1e3 * (t1 - t0), "limited_ms": 1e3 * (t2 - t1)}
        if plain.success:
            row["uniform_arrival"] = plain.metrics["arrival_time_s"]
        if limited.success:
            lp = limited.path
            bodies = [(b.robot, b.waypoints, b.times, b.repeat) for b in cubes.bodies]
            row.update(
                limited_arrival=limited.metrics["arrival_time_s"],
                peak_acceleration=max(limited.metrics["peak_joint_acceleration"]),
                waypoints=len(lp.configs),
                recheck_collisions=checker.moving_collisions(lp.configs, lp.times, lp.departures, bodies, acceleration=acc),
            )
        rows.append(row)
    return rows


def summary(rows: List[Dict[str, Any]], acceleration: float) -> str:
    lines = [
        "| arm | queries | solved: uniform / limited | arrival ratio (median) | planning time ratio (median) | planning ms, uniform / limited (median) | peak joint acceleration (max) | invalid on re-check |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for case in dict.fromkeys(r["case"] for r in rows):
        rs = [r for r in rows if r["case"] == case]
        both = [r for r in rs if r["uniform_solved"] and r["limited_solved"]]
        solved = [r for r in rs if r["limited_solved"]]
        ratio = np.median([r["limited_arrival"] / r["uniform_arrival"] for r in both]) if both else float("nan")
        tratio = np.median([r["limited_ms"] / r["uniform_ms"] for r in rs])
        lines.append(
            f"| {case} | {len(rs)} | {sum(r['uniform_solved'] for r in rs)} / {len(solved)} | {ratio:.2f} | {tratio:.2f} | "
            f"{np.median([r['uniform_ms'] for r in rs]):.1f} / {np.median([r['limited_ms'] for r in rs]):.1f} | "
            f"{max((r['peak_acceleration'] for r in solved), default=float('nan')):.3f} (limit {acceleration:g}) | {sum(r['recheck_collisions'] > 0 for r in solved)} of {len(solved)} |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arms", default="arm,ur5")
    ap.add_argument("--queries", type=int, default=20)
    ap.add_argument("--acceleration", type=float, default=2.0, help="every joint's limit, rad/s^2")
    ap.add_argument("--out", default=None, help="folder for acceleration.csv and acceleration.md")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    rows = [r for case in filter(None, args.arms.split(",")) for r in arm_case(case, args.queries, args.acceleration)]
    table = summary(rows, args.acceleration)
    print(table)
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "acceleration.csv"), "w", newline="") as fh:
            keys = list(dict.fromkeys(k for r in rows for k in r))
            w = csv.DictWriter(fh, fieldnames=keys)
            w.writeheader()
            w.writerows(rows)
        with open(os.path.join(args.out, "acceleration.md"), "w") as fh:
            fh.write(f"T2 with waiting among 6 cubes, smoothed, {args.queries} queries per arm, every joint limited to {args.acceleration:g} rad/s^2 ({machine()}).\n\n{table}\n")


if __name__ == "__main__":
    main()
