"""Waiting at the paper's largest obstacle counts: T2 (the paper's robot, never waits), T2 with
waiting, and SIPP replanning from scratch run as an exhaustive search (a validation budget far
above anything the grid needs), on the same roadmap and obstacles, every returned path
re-checked by the independent checker (tests/independent.py).

    python benches/waiting.py [--scenes ...] [--seeds 10] [--workers 2] [--out DIR]

For each scene of the paper's grid and roadmap seed 1..N (the roadmap in the paper's
`resolution` mode, as the experiments build it): the scene's query among its largest count of
random bodies (seeded by the roadmap seed, as benches/paper.py draws them). Reports per scene:
solved by each planner, whether T2 with waiting solves every case the exhaustive search solves,
median query times and their ratios, arrival times (T2-wait against the exhaustive search's,
which is the earliest in the roadmap up to the departure step), and paths found invalid by the
re-check (the goal: 0). Writes `waiting.csv` and `waiting-cases.md` into DIR.
"""

from __future__ import annotations

import argparse
import csv
import io
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Dict, List

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))

PLANNERS = (("t2", False), ("t2-wait", True), ("replan-wait", True))
COLUMNS = ["scene", "seed", "obstacles", "planner", "success", "strategy", "query_time_s", "arrival_time_s", "wait_time_s", "collision_checks", "recheck_collisions"]


def run_case(scene_name: str, seed: int, paper_envs: str, exhaustive: int, factor: float, skip: tuple = ()) -> List[Dict[str, Any]]:
    import morseplan as mp
    from independent import SpaceTimeChecker
    from morseplan.experiments import GRID, load_scene

    scene, robot, start, goal, samples, body, bounds = load_scene(scene_name, paper_envs)
    rm = mp.Roadmap.build(scene, robot, samples=samples, seed=seed, validation="resolution")
    planner = mp.RecoveryPlanner(rm, start, goal)
    count = max(GRID[scene_name])
    obstacles = mp.MovingObstacles.random(rm, count, seed=seed, body=body, avoid=start, bounds=bounds)
    bodies = [(b.robot, b.waypoints, b.times, b.repeat) for b in obstacles.bodies]
    space = rm.space
    checker = SpaceTimeChecker(scene, robot, space["weights"], space["resolution"], factor=factor)
    rows = []
    for name, wait in PLANNERS:
        if name in skip:
            continue
        core_name = name.replace("-wait", "")
        kwargs = {"max_expansions": exhaustive} if name == "replan-wait" else {}
        r = planner.plan(obstacles, core_name, wait=wait, **kwargs)
        m = r.metrics
        hits = checker.moving_collisions(r.path.configs, r.path.times, r.path.departures, bodies) if r.success else 0
        rows.append(
            {
                "scene": scene_name,
                "seed": seed,
                "obstacles": count,
                "planner": name,
                "success": int(r.success),
                "strategy": r.strategy,
                "query_time_s": m["query_time_s"],
                "arrival_time_s": m["arrival_time_s"],
                "wait_time_s": m["wait_time_s"],
                "collision_checks": m["collision_checks"],
                "recheck_collisions": hits,
            }
        )
    return rows


def summary(rows: List[Dict[str, Any]]) -> str:
    lines = [
        "| scene | obstacles | solved T2 / T2-wait / exhaustive | T2-wait solves all the exhaustive search solves | median query ms T2 / T2-wait / exhaustive | T2-wait / T2: medians (all cases; both solve), median per case | exhaustive / T2-wait | arrival T2-wait / exhaustive (median, max) | re-check collisions |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for scene in dict.fromkeys(r["scene"] for r in rows):
        by = {p: {r["seed"]: r for r in rows if r["scene"] == scene and r["planner"] == p} for p, _ in PLANNERS}
        seeds = sorted(by["t2"])
        solved = [sum(by[p][s]["success"] for s in seeds) for p, _ in PLANNERS]
        ex_solved = [s for s in seeds if by["replan-wait"][s]["success"]]
        missed = [s for s in ex_solved if not by["t2-wait"][s]["success"]]
        med = [1000 * float(np.median([by[p][s]["query_time_s"] for s in seeds])) for p, _ in PLANNERS]
        both = [s for s in ex_solved if by["t2-wait"][s]["success"]]
        arr = [by["t2-wait"][s]["arrival_time_s"] / by["replan-wait"][s]["arrival_time_s"] for s in both]
        arr_txt = f"{np.median(arr):.3f}, {max(arr):.3f}" if arr else "-"
        # A failed query's time is not the time of a plan: the fair comparison is over the
        # queries both planners answer (the medians of all cases are given too).
        answered = [s for s in seeds if by["t2"][s]["success"] and by["t2-wait"][s]["success"]]
        med_both = [float(np.median([by[p][s]["query_time_s"] for s in answered])) if answered else float("nan") for p in ("t2", "t2-wait")]
        per_case = float(np.median([by["t2-wait"][s]["query_time_s"] / by["t2"][s]["query_time_s"] for s in answered])) if answered else float("nan")
        hits = sum(r["recheck_collisions"] for r in rows if r["scene"] == scene)
        ok = "yes" if not missed else f"no (seeds {missed})"
        lines.append(
            f"| {scene} | {by['t2'][seeds[0]]['obstacles']} | {solved[0]} / {solved[1]} / {solved[2]} of {len(seeds)} | {ok} | {med[0]:.1f} / {med[1]:.1f} / {med[2]:.1f} | "
            f"{med[1] / med[0]:.2f}x; {med_both[1] / med_both[0]:.2f}x, {per_case:.2f}x | {med[2] / med[1]:.1f}x | {arr_txt} | {hits} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    from common import DEFAULT_PAPER_ENVS, machine
    from morseplan._output import atomic_write
    from morseplan.experiments import AUTHORS, GRID

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=list(GRID), choices=list(GRID))
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=1, help="run seeds FIRST..FIRST+SEEDS-1 (to add seeds to an earlier run)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--exhaustive", type=int, default=5_000_000, help="validation budget of the exhaustive search")
    ap.add_argument("--factor", type=float, default=1.0, help="re-check this many times finer than the resolution")
    ap.add_argument("--paper-envs", default=DEFAULT_PAPER_ENVS)
    ap.add_argument("--out", default=".")
    ap.add_argument(
        "--reuse-exhaustive",
        metavar="CSV",
        help="take the exhaustive search's rows from an earlier waiting.csv (same roadmaps and bodies: its result does not depend on T2) instead of running it again",
    )
    args = ap.parse_args()
    reused: Dict[tuple, Dict[str, Any]] = {}
    if args.reuse_exhaustive:
        with open(args.reuse_exhaustive, newline="", encoding="utf-8") as fh:
            for r in csv.DictReader(fh):
                if r["planner"] == "replan-wait":
                    typed = {k: (int(v) if k in ("seed", "obstacles", "success", "collision_checks", "recheck_collisions") else float(v) if k.endswith("_s") else v) for k, v in r.items()}
                    reused[(r["scene"], int(r["seed"]))] = typed
    scenes = [s for s in args.scenes if s not in AUTHORS or os.path.isdir(args.paper_envs)]
    jobs = [(s, seed) for s in scenes for seed in range(args.first_seed, args.first_seed + args.seeds)]
    rows: List[Dict[str, Any]] = []
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(run_case, s, seed, args.paper_envs, args.exhaustive, args.factor, ("replan-wait",) if (s, seed) in reused else ()): (s, seed) for s, seed in jobs}
        for f in as_completed(futures):
            case = f.result()
            s, seed = futures[f]
            if (s, seed) in reused:
                case.append(reused[(s, seed)])
            rows.extend(case)
            got = {r["planner"]: r for r in case}
            print(
                f"{s} seed {seed}: " + ", ".join(f"{p} {'ok' if r['success'] else 'failed'} {1000 * r['query_time_s']:.0f} ms" for p, r in got.items()) + f"  ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    order = {s: i for i, s in enumerate(GRID)}
    rows.sort(key=lambda r: (order[r["scene"]], r["seed"], [p for p, _ in PLANNERS].index(r["planner"])))
    os.makedirs(args.out, exist_ok=True)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS)
    w.writeheader()
    w.writerows(rows)

    def text(body: str):
        def write(tmp: str) -> None:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(body)

        return write

    atomic_write(os.path.join(args.out, "waiting.csv"), text(buf.getvalue()))
    table = summary(rows)
    atomic_write(
        os.path.join(args.out, "waiting-cases.md"),
        text(
            f"machine: {machine()}; roadmap seeds {args.first_seed}-{args.first_seed + args.seeds - 1}, exhaustive budget {args.exhaustive:,} validations, re-check factor {args.factor:g}\n\n" + table
        ),
    )
    print(table)


if __name__ == "__main__":
    main()
