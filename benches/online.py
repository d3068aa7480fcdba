"""The online planner in a control loop (issue #21): ``OnlinePlanner.update`` latency over a
run with a prediction every 0.1 s, what the updates did, and an independent re-check of the
motion the robot executed among the true bodies.

    nice python benches/online.py [--cases house,office,arm,ur5] [--seeds 3] [--seconds 60]
        [--deviation 0.3] [--out docs/results]

Cases: House among 10 bodies, Office among 25 (the paper's counts and bodies), the built-in
`arm` among 10 moving 8 cm cubes, and the UR5 as shipped (meshes, with its SRDF, from
example-robot-data) in the cell of benches/robots.py among 10 cubes. Per case and seed: one
roadmap, the bodies drawn as the paper does, their true motion deviating by D
(``Execution.truth``), then the loop of examples/online_tracker.py (noisy observations,
filtered constant-velocity predictions over 2 s, the robot following the latest valid plan).
The executed motion is re-checked against the true bodies by tests/independent.py (own
kinematics and interpolation, python-fcl on the meshes). Latency is the core's own time of
each update (GIL released); medians and p99 over all updates of a case. Writes online.csv and
online.md into --out.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from typing import Any, Dict, List, Tuple

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))
sys.path.insert(0, os.path.join(HERE, "..", "examples"))

from online_tracker import simulate  # noqa: E402

import morseplan as mp  # noqa: E402
from common import machine  # noqa: E402

#: (moving bodies, roadmap samples: None for the scene's own) per case.
CASES: Dict[str, Tuple[int, Any]] = {"house": (10, None), "office": (25, None), "arm": (10, None), "ur5": (10, 2000)}
COLUMNS = ["case", "seed", "bodies", "deviation", "updates", "kept", "recovered", "failed", "median_ms", "p99_ms", "max_ms", "arrived", "recheck_collisions", "recheck_samples", "wall_s"]


def built_in(name: str, seed: int, count: int) -> Tuple[mp.RecoveryPlanner, mp.MovingObstacles, Any]:
    b = mp.scenes.load(name)
    rm = mp.Roadmap.build(b.scene, b.robot, samples=b.samples, seed=seed)
    planner = mp.RecoveryPlanner(rm, b.start, b.goal)
    given = mp.MovingObstacles.random(rm, count, seed=seed, body=b.obstacle_robot, avoid=b.start, bounds=b.obstacle_bounds)
    return planner, given, (b.scene, b.robot)


def mesh_arm(seed: int, count: int, samples: int) -> Tuple[mp.RecoveryPlanner, mp.MovingObstacles, Any]:
    from robots import CUBE, SPEED, arm_files, cell_for, problems

    urdf, srdf = arm_files("ur5")
    robot = mp.Robot.from_urdf(urdf, srdf=srdf)
    scene, info = cell_for(robot)
    rm = mp.Roadmap.build(scene, robot, samples=samples, seed=seed)
    start, goal = problems(rm, 1, seed=7)[0]
    planner = mp.RecoveryPlanner(rm, start, goal)
    body = mp.Robot.free_box((CUBE, CUBE, CUBE), name="cube")
    given = mp.MovingObstacles.random(rm, count, seed=seed, speed=SPEED, body=body, avoid=start, bounds=info["cube_bounds"])
    return planner, given, (scene, robot)


def run_case(case: str, seed: int, seconds: float, deviation: float) -> Dict[str, Any]:
    from independent import SpaceTimeChecker

    count, samples = CASES[case]
    planner, given, (scene, robot) = mesh_arm(seed, count, samples) if case == "ur5" else built_in(case, seed, count)
    t0 = time.perf_counter()
    out = simulate(planner, given, seconds=seconds, deviation=deviation, seed=seed)
    wall = time.perf_counter() - t0
    m = out["motion"]
    space = planner.roadmap.space
    checker = SpaceTimeChecker(scene, robot, space["weights"], space["resolution"])
    truth = [(b.robot, b.waypoints, b.times, b.repeat) for b in out["truth"].bodies]
    collisions = checker.moving_collisions(np.asarray(m.configs), np.asarray(m.arrive), np.asarray(m.depart), truth)
    lat = out["latency"]
    a = out["answers"]
    return {
        "case": case, "seed": seed, "bodies": count, "deviation": deviation, "updates": lat["updates"],
        "kept": a.get("kept", 0), "recovered": a.get("recovered", 0), "failed": a.get("failed", 0),
        "median_ms": 1e3 * lat["median"], "p99_ms": 1e3 * lat["p99"], "max_ms": 1e3 * lat["max"],
        "arrived": int(out["arrived"]), "recheck_collisions": collisions, "recheck_samples": len(m.configs), "wall_s": round(wall, 2),
        "_latencies": list(out["online"].latencies_s),
    }


def totals(rs: List[Dict[str, Any]]):
    """k -> the sum of column k over the rows rs."""
    return lambda k: sum(r[k] for r in rs)


def summary(rows: List[Dict[str, Any]]) -> str:
    """One markdown row per case: latency over all its updates, counts summed over seeds."""
    lines = ["| case | bodies | seeds | updates | kept / recovered / failed | median ms | p99 ms | max ms | arrived | contacts (independent) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for case in dict.fromkeys(r["case"] for r in rows):
        rs = [r for r in rows if r["case"] == case]
        lat = np.array([x for r in rs for x in r["_latencies"]])
        s = totals(rs)
        lines.append(
            f"| {case} | {rs[0]['bodies']} | {len(rs)} | {s('updates')} | {s('kept')} / {s('recovered')} / {s('failed')} | {1e3 * np.median(lat):.3f} | "
            f"{1e3 * np.percentile(lat, 99):.2f} | {1e3 * lat.max():.1f} | {s('arrived')}/{len(rs)} | {s('recheck_collisions')} |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--deviation", type=float, default=0.3)
    ap.add_argument("--out", default=None, help="folder for online.csv and online.md")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    rows = []
    for case in args.cases.split(","):
        if case not in CASES:
            raise SystemExit(f"unknown case {case!r} (valid: {', '.join(CASES)})")
        for seed in range(1, args.seeds + 1):
            r = run_case(case, seed, args.seconds, args.deviation)
            rows.append(r)
            print(f"  {case} seed {seed}: {r['updates']} updates (kept {r['kept']}, recovered {r['recovered']}, failed {r['failed']}), median {r['median_ms']:.3f} ms, p99 {r['p99_ms']:.2f} ms, "
                  f"arrived {bool(r['arrived'])}, contacts {r['recheck_collisions']} of {r['recheck_samples']} waypoints re-checked, wall {r['wall_s']} s", flush=True)
    table = summary(rows)
    print(table)
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "online.csv"), "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
        with open(os.path.join(args.out, "online.md"), "w") as fh:
            fh.write(f"Online planner, {args.seconds:g} s runs at 10 Hz, D = {args.deviation}, seeds 1-{args.seeds} ({machine()}).\n\n{table}\n")


if __name__ == "__main__":
    main()
