"""Homotopy classes of the diverse paths, and what they are worth for recovery (issue #14).

    python benches/homotopy.py classes  [--seeds 5] [--paper-envs DIR]
    python benches/homotopy.py recovery [--seeds 10] [--scenes authors-office:25 authors-house:10 office:25 house:10]

``classes``: on the authors' House and Office, four queries each (the authors' XML query and
three of ours, `QUERIES`), roadmap seeds 1..N, 10,000 samples: how many pairwise
non-homotopic classes the k = 10 diverse paths hold within 1.5x the shortest length, counted by
the independent winding-number checker of the tests (tests/homotopy.py: angle sums round points
of the shapely footprints, nothing shared with the core), for diversity="homotopy" and
"signature"; how many classes the roadmap has there (the core's exhaustive class search,
``min_classes=10``, capped at 10); and the time of ``diverse_paths(k=10)`` (median of 5).

``recovery``: T2 on the same roadmaps (seed s) and moving obstacles (seed s) with the diverse
paths of each rule, the robot allowed to wait (the default) or not (the paper's model; `--wait`
chooses): runs solved, how (direct / deflected / fallback), median repair and query
time (each run's the least of `--repeats` identical runs, against the noise of a shared
machine), mean solution length. Roadmaps use the experiments' validation (the paper's
resolution rule), as benches/paper.py does.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Dict, List

import numpy as np

import morseplan as mp
from common import DEFAULT_PAPER_ENVS, load, machine, median_ms

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
from homotopy import largest_non_homotopic_set, obstacle_points  # noqa: E402  (the independent checker)

#: Queries per scene: None is the authors' (their CfgExamples*.xml); then ours, chosen to cross
#: the scene (free configurations, fixed here for repeatability).
QUERIES = {
    "authors-house": [None, ((-40.0, -70.0, 0.0), (60.0, 70.0, 0.0)), ((-70.0, 0.0, 0.0), (70.0, -70.0, 0.0)), ((-60.0, 60.0, 1.57), (40.0, -30.0, 0.0))],
    "authors-office": [None, ((-150.0, -100.0, 0.0), (150.0, 100.0, 0.0)), ((100.0, -50.0, 0.0), (-100.0, 50.0, 0.0)), ((0.0, 100.0, 0.0), (0.0, -100.0, 0.0))],
}
BUDGET = 1.5
DIVERSITY = ("homotopy", "signature")


def within(paths: List[mp.Path]) -> List[mp.Path]:
    shortest = min(p.length for p in paths)
    return [p for p in paths if p.length <= BUDGET * shortest + 1e-9]


def timed(f, repeats: int = 5):
    ts, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t)
    return out, float(np.median(ts))


def classes(seeds: int, paper_envs: str) -> None:
    for name, queries in QUERIES.items():
        scene, robot, s0, g0, samples, _, _ = load(name, paper_envs)
        points = obstacle_points(scene)
        rows: Dict[str, List[int]] = {d: [] for d in DIVERSITY}
        available, times = [], {d: [] for d in DIVERSITY}
        print(f"\n{name}: k = 10, classes within {BUDGET}x the shortest (independent checker)")
        print(f"  {'query':>5} {'seed':>4} {'available':>9} {'homotopy':>8} {'signature':>9} {'ms homotopy':>11} {'ms signature':>12} {'core labels agree':>13}")
        for seed in range(1, seeds + 1):
            rm = mp.Roadmap.build(scene, robot, samples=samples, seed=seed)
            for qi, q in enumerate(queries):
                s, g = (s0, g0) if q is None else q
                exact = rm.diverse_paths(s, g, k=10, min_classes=10)
                available.append(len({p.homotopy for p in within(exact)}))
                counts, labels = {}, {}
                for d in DIVERSITY:
                    paths, dt = timed(lambda rm=rm, s=s, g=g, d=d: rm.diverse_paths(s, g, k=10, diversity=d))
                    counts[d] = len(largest_non_homotopic_set([p.configs for p in within(paths)], points))
                    labels[d] = len({p.homotopy for p in within(paths)})
                    rows[d].append(counts[d])
                    times[d].append(dt)
                agree = "yes" if labels == counts else f"no {labels}"
                print(
                    f"  {qi:>5} {seed:>4} {available[-1]:>9} {counts['homotopy']:>8} {counts['signature']:>9} {1000 * times['homotopy'][-1]:>11.2f} {1000 * times['signature'][-1]:>12.2f} {agree:>13}",
                    flush=True,
                )
        for d in DIVERSITY:
            got = np.array(rows[d])
            avail = np.array(available)
            short = int(np.sum(got < np.minimum(avail, 3)))
            rich = avail >= 5
            print(
                f"  {d:>9}: median {np.median(got):.1f} classes (available {np.median(avail):.1f}), min {got.min()}, "
                f"cases below min(3, available): {short} of {len(got)}; median where >= 5 available: {np.median(got[rich]) if rich.any() else float('nan'):.1f}; "
                f"diverse_paths median {1000 * np.median(times[d]):.2f} ms"
            )


def recovery(specs: List[str], seeds: int, paper_envs: str, repeats: int, waits: List[bool]) -> None:
    for spec in specs:
        name, count = spec.split(":")
        try:
            scene, robot, start, goal, samples, body, bounds = load(name, paper_envs)
        except FileNotFoundError as e:
            print(f"{name}: skipped: {e}")
            continue
        cases = [(d, w) for w in waits for d in DIVERSITY]
        stats = {c: {"solved": 0, "direct": 0, "deflected": 0, "fallback": 0, "repair": [], "query": [], "length": [], "tried": []} for c in cases}
        for seed in range(1, seeds + 1):
            rm = mp.Roadmap.build(scene, robot, samples=samples, seed=seed, validation="resolution")
            obstacles = mp.MovingObstacles.random(rm, int(count), seed=seed, body=body, avoid=start, bounds=bounds)
            planners = {d: mp.RecoveryPlanner(rm, start, goal, diversity=d) for d in DIVERSITY}
            for d, w in cases:
                runs = [planners[d].plan(obstacles, "t2", max_expansions=20_000, wait=w) for _ in range(repeats)]
                r = runs[0]
                st = stats[(d, w)]
                st["solved"] += r.success
                if r.strategy in ("direct", "deflected", "fallback"):
                    st[r.strategy] += 1
                st["repair"].append(min(x.metrics["repair_time_s"] for x in runs))
                st["query"].append(min(x.metrics["query_time_s"] for x in runs))
                st["tried"].append(r.metrics["paths_tried"])
                if r.success:
                    st["length"].append(r.metrics["length"])
        print(f"\n{name}, {count} moving obstacles, seeds 1-{seeds} (roadmap and obstacles), T2")
        print(f"  {'diversity':>9} {'wait':>5} {'solved':>7} {'direct':>6} {'deflected':>9} {'fallback':>8} {'median repair ms':>16} {'median query ms':>15} {'mean length':>11} {'median tried':>12}")
        for d, w in cases:
            st = stats[(d, w)]
            length = np.mean(st["length"]) if st["length"] else float("nan")
            print(
                f"  {d:>9} {'yes' if w else 'no':>5} {st['solved']:>4}/{seeds:<2} {st['direct']:>6} {st['deflected']:>9} {st['fallback']:>8} {median_ms(st['repair']):>16.3f} {median_ms(st['query']):>15.3f} {length:>11.1f} {np.median(st['tried']):>12.1f}",
                flush=True,
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("classes", "recovery"))
    ap.add_argument("--seeds", type=int, default=None, help="seeds 1..N (default: 5 for classes, 10 for recovery)")
    ap.add_argument("--scenes", nargs="+", default=["authors-office:25", "authors-house:10", "office:25", "house:10"], help="recovery: NAME:OBSTACLES")
    ap.add_argument("--paper-envs", default=DEFAULT_PAPER_ENVS)
    ap.add_argument("--repeats", type=int, default=3, help="recovery: identical runs per case, the least time kept")
    ap.add_argument("--wait", choices=("both", "yes", "no"), default="both", help="recovery: the robot may wait (yes), not (no: the paper's model), or both")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    if args.what == "classes":
        classes(args.seeds or 5, args.paper_envs)
    else:
        waits = {"both": [True, False], "yes": [True], "no": [False]}[args.wait]
        recovery(args.scenes, args.seeds or 10, args.paper_envs, args.repeats, waits)


if __name__ == "__main__":
    main()
