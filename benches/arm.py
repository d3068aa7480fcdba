"""A 7-DOF arm of 61 collision spheres (the built-in `arm`: URDF with an SRDF) at a table with a
shelf of 12 primitives, with moving 8 cm cubes: configuration checks, roadmap build, static
queries and T2 among the cubes, in both validation modes.

    python benches/arm.py [--samples 10000] [--obstacles 6] [--seeds 5]

Reports medians. The core's own loops are in `cargo bench -p morseplan-core --bench arm`.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import morseplan as mp
from common import machine, median_ms


def config_checks(rm: mp.Roadmap, n: int = 200_000) -> tuple:
    """Seconds per check: one call on n configurations, and one Python call per check."""
    rng = np.random.default_rng(0)
    lo, hi = np.array(rm.space["lower"]), np.array(rm.space["upper"])
    qs = lo + rng.random((n, rm.dof)) * (hi - lo)
    t = time.perf_counter()
    free = rm.valid(qs)
    batch = (time.perf_counter() - t) / n
    t = time.perf_counter()
    for q in qs[:20_000]:
        rm.is_valid(q)
    single = (time.perf_counter() - t) / 20_000
    return batch, single, float(free.mean())


def problems(rm: mp.Roadmap, arm, count: int):
    """The scene's query and random valid pairs that the roadmap joins."""
    out = [(arm.start, arm.goal)]
    verts = rm.vertices()
    rng = np.random.default_rng(1)
    comp = rm.components()
    while len(out) < count:
        i, j = rng.integers(len(verts), size=2)
        if comp[i] == comp[j] and rm.distance(verts[i], verts[j]) > 2 * rm.radius:
            out.append((verts[i], verts[j]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--obstacles", type=int, default=6)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--speed", type=float, default=0.3, help="robot and cube speed")
    args = ap.parse_args()
    arm = mp.scenes.load("arm")
    print(f"machine: {machine()}")
    print(f"arm: {arm.robot.dof} DOF, {arm.robot.core().num_spheres} spheres, {len(arm.robot.core().self_collision_pairs)} self-collision pairs, {arm.scene.num_obstacles} obstacles")
    for validation in ("resolution", "certified"):
        builds = []
        rm = None
        for seed in range(1, 4):
            rm = mp.Roadmap.build(arm.scene, arm.robot, samples=args.samples, seed=seed, validation=validation)
            builds.append(rm.build_time_s)
        st = rm.build_stats
        print(f"\n[{validation}] roadmap {rm.num_vertices} vertices, {rm.num_edges} edges, {rm.topology.num_critical} critical points")
        print(f"  build with topology, median of 3: {np.median(builds):.2f} s (complex {st['complex_s']:.2f} s, UOBPRM {st['obstacle_points_s']:.2f} s)")
        batch, single, free = config_checks(rm)
        print(f"  config check: {1e6 * batch:.3f} us in a batch, {1e6 * single:.2f} us per Python call ({100 * free:.0f}% of uniform samples free)")
        qs = []
        for s, g in problems(rm, arm, 7):
            t = time.perf_counter()
            rm.query(s, g)
            qs.append(time.perf_counter() - t)
        print(f"  static query (connect + A*), median of 7 problems: {median_ms(qs):.2f} ms")
        planner = mp.RecoveryPlanner(rm, arm.start, arm.goal)
        rows = []
        for seed in range(1, args.seeds + 1):
            obstacles = mp.MovingObstacles.random(rm, args.obstacles, seed=seed, speed=args.speed, body=arm.obstacle_robot, avoid=arm.start, bounds=arm.obstacle_bounds)
            r = planner.plan(obstacles, "t2", speed=args.speed)
            rows.append((r.success, r.metrics["query_time_s"], r.metrics["repair_time_s"], r.strategy))
        ok = [x for x in rows if x[0]]
        print(
            f"  T2 among {args.obstacles} cubes: solved {len(ok)}/{len(rows)}, query median {median_ms([x[1] for x in rows]):.1f} ms, repair {median_ms([x[2] for x in rows]):.1f} ms; {[x[3] for x in rows]}"
        )


if __name__ == "__main__":
    main()
