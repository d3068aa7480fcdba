"""T2 (the paper's recovery planner) against T1 (traffic density) and full space-time
replanning, on the same roadmap and the same moving obstacles, over 10 seeds.

    python benches/recovery.py [--scenes house:10 authors-office:25] [--seeds 10] [--paper-envs DIR]

Prints, per scene, the median query time of each planner (the paper's definition: diverse
paths + planning) and the median repair time (planning among the obstacles for a prepared query),
and the ratios to T2.
"""

from __future__ import annotations

import argparse
from typing import Tuple

import numpy as np

import morseplan as mp
from common import DEFAULT_PAPER_ENVS, load, machine, median_ms

PLANNERS: Tuple[str, ...] = tuple(mp._core.PLANNERS)


def run(name: str, count: int, seeds: int, paper_envs: str) -> dict:
    scene, robot, start, goal, samples, body, bounds = load(name, paper_envs)
    rm = mp.Roadmap.build(scene, robot, samples=samples, seed=1)
    planner = mp.RecoveryPlanner(rm, start, goal)
    rows = {p: {"query": [], "repair": [], "length": [], "success": 0, "deflected": 0} for p in PLANNERS}
    for seed in range(1, seeds + 1):
        obstacles = mp.MovingObstacles.random(rm, count, seed=seed, body=body, avoid=start, bounds=bounds)
        for p in PLANNERS:
            r = planner.plan(obstacles, p)
            rows[p]["query"].append(r.metrics["query_time_s"])
            rows[p]["repair"].append(r.metrics["repair_time_s"])
            rows[p]["success"] += r.success
            rows[p]["deflected"] += r.strategy in ("deflected", "waited")  # repaired (waiting only: "waited")
            if r.success:
                rows[p]["length"].append(r.metrics["length"])
    return {"name": name, "count": count, "build_s": rm.build_time_s, "prepare_ms": 1000 * planner.prepare_time_s, "rows": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["house:10", "authors-office:25"], help="NAME:OBSTACLES")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--paper-envs", default=DEFAULT_PAPER_ENVS)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    for spec in args.scenes:
        name, count = spec.split(":")
        try:
            res = run(name, int(count), args.seeds, args.paper_envs)
        except FileNotFoundError as e:
            print(f"{name}: skipped: {e}")
            continue
        rows = res["rows"]
        t2q, t2r = median_ms(rows["t2"]["query"]), median_ms(rows["t2"]["repair"])
        print(f"\n{name}, {count} moving obstacles, {args.seeds} seeds (build {res['build_s']:.2f} s, diverse paths {res['prepare_ms']:.2f} ms)")
        print(f"  {'planner':8} {'median query ms':>16} {'median repair ms':>17} {'ratio (query)':>14} {'ratio (repair)':>15} {'mean length':>12} {'solved':>7} {'deflected':>10}")
        for p in PLANNERS:
            q, rp = median_ms(rows[p]["query"]), median_ms(rows[p]["repair"])
            length = np.mean(rows[p]["length"]) if rows[p]["length"] else float("nan")
            print(f"  {p:8} {q:16.3f} {rp:17.3f} {q / t2q:14.1f} {rp / t2r:15.1f} {length:12.1f} {rows[p]['success']:>4}/{args.seeds} {rows[p]['deflected']:>10}")


if __name__ == "__main__":
    main()
