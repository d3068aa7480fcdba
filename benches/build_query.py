"""Build a roadmap (and its Morse topology) and answer static and diverse queries: median
timings over repeats. SCENE is a built-in scene or one of the authors' (authors-house,
authors-office, read from --paper-envs).

    python benches/build_query.py [--scene house] [--samples 10000] [--repeats 5] [--diversity homotopy]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import morseplan as mp
from common import DEFAULT_PAPER_ENVS, load, machine


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="house")
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--paper-envs", default=DEFAULT_PAPER_ENVS)
    ap.add_argument("--diversity", default="homotopy", choices=("homotopy", "signature"), help="the diverse paths' rule (default homotopy)")
    args = ap.parse_args()
    scene, robot, start, goal, _, _, _ = load(args.scene, args.paper_envs)
    print(f"machine: {machine()}")
    builds, complexes, stats = [], [], None
    for seed in range(1, args.repeats + 1):
        rm = mp.Roadmap.build(scene, robot, samples=args.samples, seed=seed)
        stats = rm.build_stats
        builds.append(stats["build_time_s"])
        complexes.append(stats["sampling_s"] + stats["complex_s"])
    print(f"{args.scene}: {rm.num_vertices} vertices, {rm.num_edges} edges, radius {rm.radius:.3f}, {rm.topology.num_critical} critical points, {rm.topology.num_regions} regions")
    print(f"  roadmap (sampling + complex), median of {args.repeats}: {1000 * np.median(complexes):.1f} ms")
    print(f"  whole build with topology (DMT), median: {1000 * np.median(builds):.1f} ms")
    q = []
    for _ in range(50):
        t = time.perf_counter()
        p = rm.query(start, goal)
        q.append(time.perf_counter() - t)
    print(f"  static query (connect + A*), median of 50: {1000 * np.median(q):.3f} ms, length {p.length:.2f}")
    d = []
    for _ in range(20):
        t = time.perf_counter()
        paths = rm.diverse_paths(start, goal, k=10, diversity=args.diversity)
        d.append(time.perf_counter() - t)
    classes = len({p.homotopy for p in paths}) if paths and paths[0].homotopy is not None else "-"
    print(f"  diverse_paths(k=10, diversity={args.diversity}), median of 20: {1000 * np.median(d):.2f} ms, {len(paths)} paths, {classes} classes")


if __name__ == "__main__":
    main()
