"""Closed-loop execution among bodies that deviate from their prediction (issue #13): success
rate and re-recovery time against the deviation level, for T2 re-recovery, SIPP replanning
from scratch in the same loop, and no replanning.

    nice python benches/execution.py [--scenes office house pipes tabletop] [--seeds 5]
        [--seeds-3d 2] [--levels 0 0.15 0.3 0.5] [--control-period 0.1] [--out docs/results]

For each scene (Office with 25 bodies, House 10, Pipes 25, Tabletop 18: the paper's largest
counts) and seed: one roadmap (built once per scene and seed), the scene's query, the random
bodies (seeded), then for every deviation level the true bodies (seeded by the same seed) and
one execution per strategy. Every execution at the middle deviation level is re-checked by the
independent checker (tests/independent.py: own kinematics, own interpolation, python-fcl)
against the true bodies. Writes `execution.csv` (one row per execution) and `execution.png`
(success rate and median re-recovery time against the deviation) into --out, and prints the
summary table of docs/results.md.
"""

from __future__ import annotations

import argparse
import csv
import os
import signal
import sys
import time
from typing import Any, Dict, List

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))

SCENES = {"office": 25, "house": 10, "pipes": 25, "tabletop": 18}
STRATEGIES = ("t2", "replan", "none")
COLUMNS = [
    "scene",
    "seed",
    "obstacles",
    "deviation",
    "strategy",
    "success",
    "arrived",
    "collisions",
    "recheck_collisions",
    "recoveries",
    "recovery_median_s",
    "recovery_p99_s",
    "recovery_max_s",
    "arrival_time_s",
    "planned_arrival_time_s",
    "initial_strategy",
    "wall_s",
    "note",
]


class WallLimit(Exception):
    """An execution ran past --wall-limit seconds of wall-clock time (the loop runs in
    simulated time, so slow re-recoveries make a long run, not a late robot)."""


def _alarm(signum: int, frame: Any) -> None:
    raise WallLimit()


def run_scene(name: str, seed: int, levels: List[float], control_period: float, middle: float, samples: int = 0, wall_limit: int = 0) -> List[Dict[str, Any]]:
    import morseplan as mp
    from independent import SpaceTimeChecker

    b = mp.scenes.load(name)
    rm = mp.Roadmap.build(b.scene, b.robot, samples=samples or b.samples, seed=seed)
    planner = mp.RecoveryPlanner(rm, b.start, b.goal)
    count = SCENES[name]
    obstacles = mp.MovingObstacles.random(rm, count, seed=seed, body=b.obstacle_robot, avoid=b.start, bounds=b.obstacle_bounds)
    space = rm.space
    checker = SpaceTimeChecker(b.scene, b.robot, space["weights"], space["resolution"])
    rows = []
    for level in levels:
        for strategy in STRATEGIES:
            t0 = time.perf_counter()
            # timing="uniform": speed 1.0 as in the recorded results (Tabletop's URDF has velocity limits).
            ex = mp.Execution(planner, obstacles, deviation=level, seed=seed, strategy=strategy, control_period=control_period, timing="uniform")
            if wall_limit:
                signal.signal(signal.SIGALRM, _alarm)
                signal.alarm(wall_limit)
            try:
                r = ex.run()
            except WallLimit:
                rows.append(
                    {
                        "scene": name,
                        "seed": seed,
                        "obstacles": count,
                        "deviation": level,
                        "strategy": strategy,
                        "success": 0,
                        "arrived": 0,
                        "collisions": 0,
                        "recheck_collisions": "",
                        "recoveries": 0,
                        "recovery_median_s": "",
                        "recovery_p99_s": "",
                        "recovery_max_s": "",
                        "arrival_time_s": "",
                        "planned_arrival_time_s": "",
                        "initial_strategy": "",
                        "wall_s": round(time.perf_counter() - t0, 3),
                        "note": f"stopped at the wall limit ({wall_limit} s)",
                        "_times": [],
                    }
                )
                continue
            finally:
                signal.alarm(0)
            wall = time.perf_counter() - t0
            e = r.execution
            assert e is not None
            recheck = ""
            if level == middle and len(r.path.configs):
                truth = [(tb.robot, tb.waypoints, tb.times, tb.repeat) for tb in ex.truth.bodies]
                recheck = checker.moving_collisions(r.path.configs, r.path.times, r.path.departures, truth)
            ts = [x["time_s"] for x in e["recoveries"]]
            rows.append(
                {
                    "scene": name,
                    "seed": seed,
                    "obstacles": count,
                    "deviation": level,
                    "strategy": strategy,
                    "success": int(e["success"]),
                    "arrived": int(e["arrived"]),
                    "collisions": e["collisions"],
                    "recheck_collisions": recheck,
                    "recoveries": len(ts),
                    "recovery_median_s": float(np.median(ts)) if ts else "",
                    "recovery_p99_s": float(np.percentile(ts, 99)) if ts else "",
                    "recovery_max_s": max(ts) if ts else "",
                    "arrival_time_s": e["arrival_time_s"] if e["arrival_time_s"] is not None else "",
                    "planned_arrival_time_s": e["planned_arrival_time_s"] if e["planned_arrival_time_s"] is not None else "",
                    "initial_strategy": e["initial_strategy"],
                    "wall_s": round(wall, 3),
                    "note": "",
                    "_times": ts,
                }
            )
    return rows


def read_rows(d: str) -> List[Dict[str, Any]]:
    """The rows of a run written into d (execution.csv, with each execution's re-recovery times
    from execution-recoveries.csv)."""
    times: Dict[tuple, List[float]] = {}
    with open(os.path.join(d, "execution-recoveries.csv")) as fh:
        for x in csv.DictReader(fh):
            times.setdefault((x["scene"], int(x["seed"]), float(x["deviation"]), x["strategy"]), []).append(float(x["time_s"]))
    rows = []
    with open(os.path.join(d, "execution.csv")) as fh:
        for x in csv.DictReader(fh):
            r: Dict[str, Any] = dict(x)
            r["seed"], r["deviation"] = int(x["seed"]), float(x["deviation"])
            for k in ("success", "arrived", "collisions", "recoveries"):
                r[k] = int(x[k])
            r["recheck_collisions"] = int(x["recheck_collisions"]) if x["recheck_collisions"] != "" else ""
            r["note"] = x.get("note") or ""
            r["_times"] = times.get((r["scene"], r["seed"], r["deviation"], r["strategy"]), [])
            rows.append(r)
    return rows


def summary(rows: List[Dict[str, Any]], levels: List[float]) -> List[Dict[str, Any]]:
    out = []
    for scene in SCENES:
        for level in levels:
            for strategy in STRATEGIES:
                sel = [r for r in rows if r["scene"] == scene and r["deviation"] == level and r["strategy"] == strategy]
                if not sel:
                    continue
                ts = [t for r in sel for t in r["_times"]]
                rechecked = [r["recheck_collisions"] for r in sel if r["recheck_collisions"] != ""]
                out.append(
                    {
                        "scene": scene,
                        "deviation": level,
                        "strategy": strategy,
                        "runs": len(sel),
                        "stopped": sum(1 for r in sel if r.get("note")),
                        "success": sum(r["success"] for r in sel) / len(sel),
                        "collisions": sum(r["collisions"] for r in sel),
                        "rechecked": len(rechecked),
                        "recheck_collisions": sum(rechecked) if rechecked else None,
                        "recoveries": len(ts),
                        "median_ms": 1000 * float(np.median(ts)) if ts else float("nan"),
                        "p99_ms": 1000 * float(np.percentile(ts, 99)) if ts else float("nan"),
                    }
                )
    return out


def figure(summ: List[Dict[str, Any]], levels: List[float], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = [s for s in SCENES if any(r["scene"] == s for r in summ)]
    fig, axes = plt.subplots(2, len(scenes), figsize=(3.6 * len(scenes), 6), squeeze=False)
    for j, scene in enumerate(scenes):
        for strategy, style in zip(STRATEGIES, ("o-", "s--", "x:")):
            sel = [r for r in summ if r["scene"] == scene and r["strategy"] == strategy]
            xs = [r["deviation"] for r in sel]
            axes[0][j].plot(xs, [100 * r["success"] for r in sel], style, label=strategy)
            if strategy != "none":
                axes[1][j].plot(xs, [r["median_ms"] for r in sel], style, label=f"{strategy} median")
                axes[1][j].plot(xs, [r["p99_ms"] for r in sel], style, alpha=0.4, label=f"{strategy} p99")
        axes[0][j].set_title(f"{scene} ({SCENES[scene]})")
        axes[0][j].set_ylim(-5, 105)
        axes[0][j].set_ylabel("success %")
        axes[1][j].set_yscale("log")
        axes[1][j].set_ylabel("re-recovery ms")
        axes[1][j].set_xlabel("deviation D")
    axes[0][0].legend(fontsize=7)
    axes[1][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def write_rows(out: str, rows: List[Dict[str, Any]]) -> None:
    """execution.csv and execution-recoveries.csv into out, each written whole or not at all."""
    from morseplan._output import atomic_write

    def text(make: Any) -> Any:
        def write(tmp: str) -> None:
            with open(tmp, "w", newline="", encoding="utf-8") as fh:
                make(fh)

        return write

    def executions(fh: Any) -> None:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)

    def recoveries(fh: Any) -> None:
        w = csv.writer(fh)
        w.writerow(["scene", "seed", "deviation", "strategy", "time_s"])
        for r in rows:
            for t in r["_times"]:
                w.writerow([r["scene"], r["seed"], r["deviation"], r["strategy"], t])

    atomic_write(os.path.join(out, "execution.csv"), text(executions))
    atomic_write(os.path.join(out, "execution-recoveries.csv"), text(recoveries))


def main(argv: "List[str] | None" = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    ap.add_argument("--seeds", type=int, default=5, help="roadmap and obstacle seeds 1..N on the 2D scenes")
    ap.add_argument("--seeds-3d", type=int, default=2, help="seeds on Pipes and Tabletop")
    ap.add_argument("--first-seed", type=int, default=1, help="run seeds FIRST..FIRST+N-1 (runs made in parts; see --combine)")
    ap.add_argument("--levels", type=float, nargs="+", default=[0.0, 0.15, 0.3, 0.5])
    ap.add_argument("--middle", type=float, default=0.3, help="the deviation level whose executions are re-checked independently")
    ap.add_argument("--control-period", type=float, default=0.1)
    ap.add_argument("--out", default=os.path.join(HERE, "..", "docs", "results"))
    ap.add_argument("--wall-limit", type=int, default=0, metavar="S", help="stop an execution after S seconds of wall-clock time (reported as unfinished; 0: no limit)")
    ap.add_argument(
        "--combine",
        nargs="+",
        metavar="DIR",
        help="no runs: read execution.csv and execution-recoveries.csv from each DIR (runs made in parts) and write the combined files, table and figure into --out",
    )
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    rows: List[Dict[str, Any]] = []
    t0 = time.perf_counter()
    if args.combine:
        for d in args.combine:
            rows += read_rows(d)
        args.scenes = [s for s in SCENES if any(r["scene"] == s for r in rows)]
        args.levels = sorted({r["deviation"] for r in rows})
    for scene in [] if args.combine else args.scenes:
        n = args.seeds if scene in ("office", "house") else args.seeds_3d
        for seed in range(args.first_seed, args.first_seed + n):
            ts = time.perf_counter()
            rows += run_scene(scene, seed, args.levels, args.control_period, args.middle, wall_limit=args.wall_limit)
            print(f"{scene} seed {seed}: {time.perf_counter() - ts:.1f} s", file=sys.stderr, flush=True)
            write_rows(args.out, rows)  # after every seed: a long run stopped keeps what it did
    write_rows(args.out, rows)
    summ = summary(rows, args.levels)
    figure(summ, args.levels, os.path.join(args.out, "execution.png"))
    print("| scene | D | strategy | runs (stopped at the wall limit) | success | collisions (core) | re-checked / collisions | re-recoveries | median ms | p99 ms |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in summ:
        rc = f"{r['rechecked']} / {r['recheck_collisions']}" if r["rechecked"] else "-"
        runs = f"{r['runs']} ({r['stopped']})" if r["stopped"] else f"{r['runs']}"
        print(f"| {r['scene']} | {r['deviation']:g} | {r['strategy']} | {runs} | {100 * r['success']:.0f}% | {r['collisions']} | {rc} | {r['recoveries']} | {r['median_ms']:.2f} | {r['p99_ms']:.2f} |")
    for scene in args.scenes:
        a = [r for r in summ if r["scene"] == scene and r["strategy"] == "t2" and r["recoveries"]]
        b = [r for r in summ if r["scene"] == scene and r["strategy"] == "replan" and r["recoveries"]]
        ta = [t for r in rows if r["scene"] == scene and r["strategy"] == "t2" for t in r["_times"]]
        tb = [t for r in rows if r["scene"] == scene and r["strategy"] == "replan" for t in r["_times"]]
        if a and b and ta and tb:
            print(f"{scene}: median re-recovery T2 {1000 * np.median(ta):.2f} ms, SIPP from scratch {1000 * np.median(tb):.2f} ms, ratio {np.median(tb) / np.median(ta):.1f}x")
    print(f"total {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
