"""The online planner in a control loop and smoothing (issue #21).

(1) ``OnlinePlanner.update`` latency over a run with a prediction every 0.1 s, what the
updates did, and an independent re-check of the motion the robot executed among the true
bodies. (2) Smoothing: T2 plans among 6 moving cubes on the arms, with and without smoothing,
each smoothed path re-checked independently.

    nice python benches/online.py [--cases house,office,arm,ur5] [--seeds 3] [--seconds 60]
        [--deviation 0.3] [--smoothing arm,ur5] [--queries 20] [--out docs/results]

Cases: House among 10 bodies, Office among 25 (the paper's counts and bodies), the built-in
`arm` among 10 moving 8 cm cubes, and the UR5 as shipped (meshes, with its SRDF, from
example-robot-data) in the cell of benches/robots.py among 10 cubes. Per case and seed: one
roadmap, the bodies drawn as the paper does, their true motion deviating by D
(``Execution.truth``), then the loop of examples/online_tracker.py (noisy observations,
filtered constant-velocity predictions over 2 s, the robot following the latest valid plan).
The executed motion is re-checked against the true bodies by tests/independent.py (own
kinematics and interpolation, python-fcl on the meshes). Latency is the core's own time of
each update (GIL released); medians and p99 over all updates of a case. Smoothing: per arm,
--queries random pairs of roadmap vertices (benches/robots.py `problems`) among 6 cubes drawn
per query, T2 with waiting (the default planner) planned twice, smooth=False and smooth=True;
median length and arrival ratios (smoothed / not), over all plans and over those with a corner
to cut (3 or more waypoints). Writes online.csv, smoothing.csv and online.md into --out.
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
    return planner, given, (b.scene, b.robot, b.obstacle_bounds)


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
    return planner, given, (scene, robot, info["cube_bounds"])


def run_case(case: str, seed: int, seconds: float, deviation: float) -> Dict[str, Any]:
    from independent import SpaceTimeChecker

    count, samples = CASES[case]
    planner, given, (scene, robot, _) = mesh_arm(seed, count, samples) if case == "ur5" else built_in(case, seed, count)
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
        "case": case,
        "seed": seed,
        "bodies": count,
        "deviation": deviation,
        "updates": lat["updates"],
        "kept": a.get("kept", 0),
        "recovered": a.get("recovered", 0),
        "failed": a.get("failed", 0),
        "median_ms": 1e3 * lat["median"],
        "p99_ms": 1e3 * lat["p99"],
        "max_ms": 1e3 * lat["max"],
        "arrived": int(out["arrived"]),
        "recheck_collisions": collisions,
        "recheck_samples": len(m.configs),
        "wall_s": round(wall, 2),
        "_latencies": list(out["online"].latencies_s),
    }


def smoothing_case(case: str, queries: int, seed: int = 1) -> List[Dict[str, Any]]:
    """T2 plans among 6 cubes on `queries` random pairs, unsmoothed then smoothed, each
    smoothed one re-checked independently against its cubes."""
    from independent import SpaceTimeChecker
    from robots import problems

    count, samples = CASES[case]
    planner, _, (scene, robot, bounds) = mesh_arm(seed, count, samples) if case == "ur5" else built_in(case, seed, count)
    rm = planner.roadmap
    checker = SpaceTimeChecker(scene, robot, rm.space["weights"], rm.space["resolution"])
    body = mp.Robot.free_box((0.08, 0.08, 0.08), name="cube")
    rows = []
    for k, (start, goal) in enumerate(problems(rm, queries, seed=11)):
        p = mp.RecoveryPlanner(rm, start, goal)
        cubes = mp.MovingObstacles.random(rm, 6, seed=100 + k, speed=0.3, body=body, avoid=start, bounds=bounds)
        plain, smooth = p.plan(cubes, smooth=False), p.plan(cubes)
        if not plain.success:
            rows.append({"case": case, "query": k, "solved": 0})
            continue
        bodies = [(b.robot, b.waypoints, b.times, b.repeat) for b in cubes.bodies]
        sp = smooth.path
        rows.append(
            {
                "case": case,
                "query": k,
                "solved": int(smooth.success),
                "waypoints": len(plain.path.configs),
                "smoothed_waypoints": len(sp.configs),
                "length": plain.metrics["length"],
                "smoothed_length": smooth.metrics["length"],
                "arrival": plain.metrics["arrival_time_s"],
                "smoothed_arrival": smooth.metrics["arrival_time_s"],
                "plan_ms": 1e3 * plain.metrics["query_time_s"],
                "smoothed_plan_ms": 1e3 * smooth.metrics["query_time_s"],
                "smoothing_ms": 1e3 * smooth.metrics.get("smoothing_time_s", 0.0),
                "recheck_collisions": checker.moving_collisions(sp.configs, sp.times, sp.departures, bodies),
            }
        )
    return rows


def smoothing_summary(rows: List[Dict[str, Any]]) -> str:
    lines = ["| arm | plans | length ratio (median; all / with corners) | arrival ratio (median; all / with corners) | smoothing ms (median) | invalid after smoothing |", "|---|---|---|---|---|---|"]
    for case in dict.fromkeys(r["case"] for r in rows):
        rs = [r for r in rows if r["case"] == case and r.get("solved")]
        corners = [r for r in rs if r["waypoints"] >= 3]
        ratio = lambda xs, k: float(np.median([r[f"smoothed_{k}"] / r[k] for r in xs])) if xs else float("nan")  # noqa: E731
        lines.append(
            f"| {case} | {len(rs)} ({len(corners)} with corners) | {ratio(rs, 'length'):.3f} / {ratio(corners, 'length'):.3f} | {ratio(rs, 'arrival'):.3f} / {ratio(corners, 'arrival'):.3f} | "
            f"{np.median([r['smoothing_ms'] for r in rs]):.2f} | {sum(r['recheck_collisions'] > 0 for r in rs)} |"
        )
    return "\n".join(lines)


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
    ap.add_argument("--smoothing", default="arm,ur5", help="arms of the smoothing measurement ('' for none)")
    ap.add_argument("--queries", type=int, default=20)
    ap.add_argument("--out", default=None, help="folder for online.csv, smoothing.csv and online.md")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    rows = []
    for case in filter(None, args.cases.split(",")):
        if case not in CASES:
            raise SystemExit(f"unknown case {case!r} (valid: {', '.join(CASES)})")
        for seed in range(1, args.seeds + 1):
            r = run_case(case, seed, args.seconds, args.deviation)
            rows.append(r)
            print(
                f"  {case} seed {seed}: {r['updates']} updates (kept {r['kept']}, recovered {r['recovered']}, failed {r['failed']}), median {r['median_ms']:.3f} ms, p99 {r['p99_ms']:.2f} ms, "
                f"arrived {bool(r['arrived'])}, contacts {r['recheck_collisions']} of {r['recheck_samples']} waypoints re-checked, wall {r['wall_s']} s",
                flush=True,
            )
    table = summary(rows) if rows else ""
    print(table)
    srows = [r for case in filter(None, args.smoothing.split(",")) for r in smoothing_case(case, args.queries)]
    stable = smoothing_summary(srows) if srows else ""
    print(stable)
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        # Only what this run measured: a run of the smoothing alone (--cases "") keeps the
        # online rows of the last run that made them, and the other way round.
        if rows:
            with open(os.path.join(args.out, "online.csv"), "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
                w.writeheader()
                w.writerows(rows)
        if srows:
            with open(os.path.join(args.out, "smoothing.csv"), "w", newline="") as fh:
                keys = list(dict.fromkeys(k for r in srows for k in r))
                w = csv.DictWriter(fh, fieldnames=keys)
                w.writeheader()
                w.writerows(srows)
        if not (rows and srows):
            return  # online.md holds both tables: written by a run that makes both
        with open(os.path.join(args.out, "online.md"), "w") as fh:
            fh.write(
                f"Online planner, {args.seconds:g} s runs at 10 Hz, D = {args.deviation}, seeds 1-{args.seeds} ({machine()}).\n\n{table}\n\n"
                f"Smoothing, T2 with waiting among 6 cubes, {args.queries} queries per arm:\n\n{stable}\n"
            )


if __name__ == "__main__":
    main()
