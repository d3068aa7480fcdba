"""Re-check campaign (issue #11): every path morseplan returns is re-checked by the independent
checker (tests/independent.py: its own kinematics, interpolation and timing, python-fcl and
shapely; it shares no code with the core).

    python benches/recheck.py                      # the full campaign: 10,000 queries
    python benches/recheck.py --queries 200 --scenes house office

For every built-in scene and the authors' Office and House (their PMPL files, see
morseplan.experiments): one roadmap, then random queries whose start and goal are free samples
(the scene's own query first), each asked as a static shortest path, as ranked diverse paths,
and among random moving obstacles (random count in the scene's range, random seed) with t2, t1
and replan. A query counts once per answer asked for (static, diverse, one per planner); every
returned path is checked: endpoints, static collisions and, among moving obstacles, collisions
with the bodies at the times the robot passes. The report is the number of queries, of paths
checked, of invalid paths (the goal: 0) and the time; `--out` writes it as JSON.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Dict, List, Optional

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))

#: Queries per scene of the full campaign (10,000 in all). Re-checking costs per configuration
#: of a path at resolution: the 2D scenes' paths are cheap, the Pipes' long and fine (16,000
#: configurations of a 9-DOF chain per path), so the light scenes take most of the queries.
FULL = {"house": 3500, "office": 3300, "authors-office": 1000, "authors-house": 800, "pipes": 100, "pipes-hetero": 100, "tabletop": 600, "arm": 600}


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), atol=1e-9))


def recheck_scene(name: str, queries: int, seed: int, paper_envs: str, samples: Optional[int] = None, k: int = 3, max_expansions: int = 20_000, factor: float = 1.0) -> Dict[str, Any]:
    """Run `queries` queries on one scene; every returned path re-checked at `factor` times
    the space's resolution (1: the documented semantics, every configuration at resolution)."""
    import morseplan as mp
    from independent import SpaceTimeChecker
    from morseplan.experiments import GRID, load_scene

    t0 = time.perf_counter()
    scene, robot, start, goal, default_samples, body, bounds = load_scene(name, paper_envs)
    rm = mp.Roadmap.build(scene, robot, samples=samples or default_samples, seed=seed)
    build_s = time.perf_counter() - t0
    space = rm.space
    chk = SpaceTimeChecker(scene, robot, space["weights"], space["resolution"], factor=factor)
    rng = np.random.default_rng(seed)
    verts = rm.vertices()
    counts = GRID[name] if name in GRID else list(mp.scenes.load(name).obstacle_range)
    out: Dict[str, Any] = {
        "scene": name,
        "dof": robot.dof,
        "samples": rm.num_vertices,
        "build_s": build_s,
        "queries": 0,
        "paths": 0,
        "invalid": 0,
        "no_path": 0,
        "placement_failed": 0,
        "by_kind": {},
        "examples": [],
    }

    def record(kind: str, path: Any, s: np.ndarray, g: np.ndarray, collisions: int, detail: str) -> None:
        bad = collisions > 0 or not (_same(path.configs[0], s) and _same(path.configs[-1], g))
        out["paths"] += 1
        kk = out["by_kind"].setdefault(kind, {"paths": 0, "invalid": 0})
        kk["paths"] += 1
        if bad:
            out["invalid"] += 1
            kk["invalid"] += 1
            if len(out["examples"]) < 10:
                out["examples"].append({"kind": kind, "detail": detail, "collisions": collisions})

    pair = 0
    logged = 0
    while out["queries"] < queries:
        if out["queries"] - logged >= 100:
            logged = out["queries"]
            print(f"  {name}: {logged} queries, {out['paths']} paths, {out['invalid']} invalid, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
        s, g = (np.asarray(start), np.asarray(goal)) if pair == 0 else (verts[rng.integers(len(verts))], verts[rng.integers(len(verts))])
        pair += 1
        detail = f"start {np.round(s, 4).tolist()} goal {np.round(g, 4).tolist()}"
        p = rm.query(s, g)
        out["queries"] += 1
        if p.success:
            record("static", p, s, g, chk.static_collisions(p.configs), detail)
        else:
            out["no_path"] += 1
        out["queries"] += 1
        for d in rm.diverse_paths(s, g, k=k):
            record("diverse", d, s, g, chk.static_collisions(d.configs), detail)
        if out["queries"] >= queries:
            break
        planner = mp.RecoveryPlanner(rm, s, g, k=k)
        count, oseed = int(rng.integers(counts[0], counts[-1] + 1)), int(rng.integers(2**63))
        try:
            obstacles = mp.MovingObstacles.random(rm, count, seed=oseed, body=body, avoid=s, bounds=bounds)
        except mp.ObstacleError:
            out["placement_failed"] += 1  # no walk keeps this start clear: no problem to plan
            continue
        bodies = [(b.robot, b.waypoints, b.times, b.repeat) for b in obstacles.bodies]
        for name_ in mp.planner.PLANNERS:
            r = planner.plan(obstacles, name_, max_expansions=max_expansions)
            out["queries"] += 1
            if r.success:
                record(name_, r.path, s, g, chk.moving_collisions(r.path.configs, r.path.times, r.path.departures, bodies), f"{detail} obstacles {count} seed {oseed}")
            else:
                out["no_path"] += 1
    out["time_s"] = time.perf_counter() - t0
    return out


def _record(rows: List[Dict[str, Any]], out: Optional[str]) -> None:
    """Write the rows so far (a long campaign keeps what it has done if it is stopped)."""
    if out:
        from morseplan.result import write_json_atomic

        write_json_atomic(out, {"rows": rows, "queries": sum(r["queries"] for r in rows), "invalid": sum(r["invalid"] for r in rows)})


def run(plan: Dict[str, int], seed: int, paper_envs: str, workers: int, samples: Optional[int] = None, factor: float = 1.0, out: Optional[str] = None) -> List[Dict[str, Any]]:
    # Heaviest first, so that the pool ends together.
    order = sorted(plan, key=lambda s: -{"tabletop": 6, "pipes-hetero": 5, "pipes": 4, "arm": 3}.get(s, 1))
    if workers <= 1:
        rows: List[Dict[str, Any]] = []
        for s in order:
            rows.append(recheck_scene(s, plan[s], seed, paper_envs, samples, factor=factor))
            r = rows[-1]
            print(f"{r['scene']}: {r['queries']} queries, {r['paths']} paths, {r['invalid']} invalid, {r['time_s']:.0f} s", file=sys.stderr, flush=True)
            _record(rows, out)
        return rows
    import multiprocessing

    rows = []
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(recheck_scene, s, plan[s], seed, paper_envs, samples, factor=factor) for s in order]
        for f in as_completed(futures):
            rows.append(f.result())
            r = rows[-1]
            print(f"{r['scene']}: {r['queries']} queries, {r['paths']} paths, {r['invalid']} invalid, {r['time_s']:.0f} s", file=sys.stderr, flush=True)
            _record(rows, out)
    return rows


def report(rows: List[Dict[str, Any]], wall_s: float) -> str:
    lines = ["| scene | DOF | queries | paths re-checked | invalid | no path | build s | time s |", "|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: r["scene"]):
        lines.append(f"| {r['scene']} | {r['dof']} | {r['queries']} | {r['paths']} | {r['invalid']} | {r['no_path']} | {r['build_s']:.1f} | {r['time_s']:.0f} |")
    tq, tp, ti = (sum(r[k] for r in rows) for k in ("queries", "paths", "invalid"))
    lines.append(f"| **all** | | **{tq}** | **{tp}** | **{ti}** | {sum(r['no_path'] for r in rows)} | | {wall_s:.0f} (wall) |")
    return "\n".join(lines)


def main(argv: Optional[List[str]] = None) -> int:
    from morseplan.experiments import AUTHORS, DEFAULT_PAPER_ENVS

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=list(FULL), choices=list(FULL))
    ap.add_argument("--queries", type=int, nargs="+", default=None, help="queries per scene, one number for all or one per --scenes entry (default: the full campaign's split, 10,000 in all)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--samples", type=int, default=None, help="roadmap samples (default: each scene's)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--factor", type=float, default=1.0, help="re-check at this many times the resolution (1: every configuration the planner's model checks; 2: twice finer)")
    ap.add_argument("--paper-envs", default=DEFAULT_PAPER_ENVS)
    ap.add_argument("--out", default=None, help="write the report as JSON")
    args = ap.parse_args(argv)
    plan = {}
    counts = args.queries or [FULL[s] for s in args.scenes]
    if len(counts) == 1:
        counts = counts * len(args.scenes)
    if len(counts) != len(args.scenes):
        ap.error("--queries takes one number, or one per scene")
    for s, n in zip(args.scenes, counts):
        if s in AUTHORS and not os.path.isdir(os.path.join(args.paper_envs, AUTHORS[s][0])):
            print(f"skipping {s}: the authors' data is not at {args.paper_envs}", file=sys.stderr)
            continue
        plan[s] = n
    t0 = time.perf_counter()
    rows = run(plan, args.seed, args.paper_envs, args.workers, args.samples, args.factor, args.out)
    wall = time.perf_counter() - t0
    print(report(rows, wall))
    if args.out:
        from morseplan.result import write_json_atomic

        write_json_atomic(args.out, {"rows": rows, "wall_s": wall, "factor": args.factor, "queries": sum(r["queries"] for r in rows), "invalid": sum(r["invalid"] for r in rows)})
    return 0 if all(r["invalid"] == 0 for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
