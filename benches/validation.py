"""What certified motions cost: the same scene, seed and queries in both validation modes
(`resolution`, the paper's rule: every configuration at the resolution; `certified`: every
part of every motion proven free). Per scene and mode: the roadmap build (topology included),
static queries (connect + A*), and T2 among moving obstacles (the paper's model, wait=False,
smooth=False: its repair time and query time).

    python benches/validation.py [--scenes house office pipes tabletop arm] [--seeds 5] [--out FILE]

Prints a markdown table (and writes it to FILE): medians, and certified / resolution ratios.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

import morseplan as mp
from common import load, machine, median_ms

# The paper's largest obstacle count per scene (the arm: its benchmark's count).
COUNTS = {"house": 10, "office": 25, "authors-office": 25, "authors-house": 10, "pipes": 25, "pipes-hetero": 70, "tabletop": 18, "arm": 6}
MODES = ("resolution", "certified")


def static_pairs(rm: mp.Roadmap, start, goal, count: int, seed: int = 1):
    """The scene's query and random pairs of roadmap vertices in one component."""
    out = [(np.asarray(start, float), np.asarray(goal, float))]
    verts, comp = rm.vertices(), rm.components()
    rng = np.random.default_rng(seed)
    while len(out) < count:
        i, j = rng.integers(len(verts), size=2)
        if comp[i] == comp[j] and rm.distance(verts[i], verts[j]) > 2 * rm.radius:
            out.append((verts[i], verts[j]))
    return out


def measure(name: str, mode: str, seeds: int, speed: float) -> dict:
    scene, robot, start, goal, samples, body, bounds = load(name)
    t = time.perf_counter()
    rm = mp.Roadmap.build(scene, robot, samples=samples, seed=1, validation=mode)
    build = time.perf_counter() - t
    queries = []
    for a, b in static_pairs(rm, start, goal, 20):
        t = time.perf_counter()
        rm.query(a, b)
        queries.append(time.perf_counter() - t)
    planner = mp.RecoveryPlanner(rm, start, goal)
    repair, query, solved = [], [], 0
    for seed in range(1, seeds + 1):
        obstacles = mp.MovingObstacles.random(rm, COUNTS[name], seed=seed, body=body, avoid=start, bounds=bounds, speed=speed)
        # The paper's model: timing="uniform" (the given speed, as in the recorded results; the
        # URDF arms have velocity limits) and no smoothing (part of query_time_s when on).
        r = planner.plan(obstacles, "t2", wait=False, speed=speed, timing="uniform", smooth=False)
        repair.append(r.metrics["repair_time_s"])
        query.append(r.metrics["query_time_s"])
        solved += int(r.success)
    return {"build_s": build, "static_ms": median_ms(queries), "repair_ms": median_ms(repair), "query_ms": median_ms(query), "solved": solved, "vertices": rm.num_vertices, "edges": rm.num_edges}


def table(results: dict, seeds: int) -> str:
    lines = [
        "| scene | mode | build s | static query ms | T2 repair ms | T2 query ms | solved | edges |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, by_mode in results.items():
        for mode in MODES:
            m = by_mode[mode]
            lines.append(f"| {name} | {mode} | {m['build_s']:.2f} | {m['static_ms']:.2f} | {m['repair_ms']:.1f} | {m['query_ms']:.1f} | {m['solved']}/{seeds} | {m['edges']:,} |")
        r, c = by_mode["resolution"], by_mode["certified"]

        def ratio(k: str, r: dict = r, c: dict = c) -> float:
            return c[k] / r[k] if r[k] > 0 else float("nan")

        lines.append(f"| {name} | certified / resolution | {ratio('build_s'):.2f}x | {ratio('static_ms'):.2f}x | {ratio('repair_ms'):.2f}x | {ratio('query_ms'):.2f}x | | |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["house", "office", "pipes", "tabletop", "arm"], choices=sorted(COUNTS))
    ap.add_argument("--seeds", type=int, default=5, help="obstacle seeds per scene")
    ap.add_argument("--out", help="also write the table to this markdown file")
    args = ap.parse_args()
    print(f"machine: {machine()}", flush=True)
    results = {}
    for name in args.scenes:
        speed = 0.3 if name == "arm" else 1.0
        results[name] = {}
        for mode in MODES:
            results[name][mode] = m = measure(name, mode, args.seeds, speed)
            print(
                f"{name:15s} {mode:10s} build {m['build_s']:7.2f} s  static {m['static_ms']:7.2f} ms  T2 repair {m['repair_ms']:8.1f} ms  query {m['query_ms']:8.1f} ms  solved {m['solved']}/{args.seeds}",
                flush=True,
            )
    text = table(results, args.seeds)
    print(text)
    if args.out:
        folder = os.path.dirname(os.path.abspath(args.out))
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-")
        with os.fdopen(fd, "w") as fh:
            fh.write(f"machine: {machine()}\n\n" + text)
        os.replace(tmp, args.out)


if __name__ == "__main__":
    main()
